"""Runs EDISON (pymeanshift) on 8-bit images; executed by the EDISON virtualenv.

Usage: python _edison_worker.py IN.npy OUT_LABELS.npy  -> prints seconds and regions.
"""
import sys
import time

import numpy as np
import pymeanshift

img = np.load(sys.argv[1])
t0 = time.perf_counter()
_, labels, n = pymeanshift.segment(img, spatial_radius=7, range_radius=6.5, min_density=50)
dt = time.perf_counter() - t0
np.save(sys.argv[2], labels.astype(np.int32))
print(f"{dt:.4f} {n}")
