"""Whole-scene timings with a per-stage breakdown (one process, compiled kernels warm).

    .venv/bin/python benchmarks/scene_timing.py [--rover 5] [--tof 8]

Rover: 1024 x 1024 FFL + XYZ synthetic scenes, every stage (target: median <= 4 s on
this 2-core machine). TOF: 176 x 144 frames, every stage, two feature sizes (target:
median <= 1 s). A first scene is run and discarded so compilation is not counted.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rover", type=int, default=5)
    ap.add_argument("--tof", type=int, default=8)
    a = ap.parse_args()
    from rockcat.config import load_config
    from rockcat.process import run_pipeline
    from rockcat.scan import scan_roots
    from rockcat.synth.archive import synth

    out = Path(tempfile.mkdtemp())
    synth(out, rover=a.rover + 1, tof=a.tof + 1, seed=11)
    cfg = load_config(None)
    enabled = cfg.enabled_sources()
    scenes = sorted(scan_roots([out / "archive"], enabled).scenes, key=lambda s: s.scene_id)
    for kind, target in (("rover", 4.0), ("tof", 1.0)):
        group = [s for s in scenes if s.kind == kind]
        if len(group) < 2:  # --rover 0 / --tof 0: nothing to time past the warm-up
            continue
        run_pipeline(group[0], cfg)  # warm-up: compile / load caches
        rows = [run_pipeline(s, cfg)[1] for s in group[1:]]
        stages = list(rows[0])
        med = {k: float(np.median([r[k] for r in rows])) for k in stages}
        total = float(np.median([sum(r.values()) for r in rows]))
        print(f"{kind}: {len(rows)} scenes, median total {total:.2f} s (target <= {target:g} s) "
              f"{'MET' if total <= target else 'MISSED'}")
        for k in stages:
            print(f"    {k:10s} {med[k]:6.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
