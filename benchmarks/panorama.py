"""A 12,000-pixel panorama through the image-only rover pipeline: seconds per stage and
peak memory.

    .venv/bin/python benchmarks/panorama.py [--data ../shared/data] [--width 12000] [--height 1200]

The picture is made from the shared MarsScapes panoramas, scaled to ``--height`` and
laid side by side until ``--width`` (a temporary file, never in the repository). It is
loaded by the ``image`` source and run through every rover stage as a Dask worker runs
it; the pixel model works at a 512-pixel shorter side in 512 x 512 tiles, so its memory
does not grow with the width. Printed: the stage timings, rocks found and the process's
peak resident memory.
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from PIL import Image


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path("../shared/data"))
    ap.add_argument("--width", type=int, default=12000)
    ap.add_argument("--height", type=int, default=1200)
    a = ap.parse_args()
    from rockcat.config import load_config
    from rockcat.plugin import sources
    from rockcat.process import run_pipeline

    Image.MAX_IMAGE_PIXELS = None
    parts, width = [], 0
    for f in sorted((a.data / "marsscapes" / "images").glob("*.jpg")):
        with Image.open(f) as im:
            im = im.convert("RGB")
            im = im.resize((round(im.width * a.height / im.height), a.height), Image.LANCZOS)
        parts.append(np.asarray(im))
        width += im.width
        if width >= a.width:
            break
    pano = np.concatenate(parts, axis=1)[:, : a.width]
    d = Path(tempfile.mkdtemp(prefix="rockcat-pano-"))
    Image.fromarray(pano).save(d / "panorama.png")
    src = sources()["image"]
    scene = next(iter(src.scan(d, [d / "panorama.png"])))
    cfg = load_config(None)
    t0 = time.perf_counter()
    state, timings = run_pipeline(scene, cfg)
    total = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    rocks = int(state["rocks"].values.max())
    print(f"panorama {pano.shape[1]} x {pano.shape[0]} px: {total:.1f} s, {rocks} rocks, "
          f"peak RSS {peak:.0f} MiB")
    print("  " + ", ".join(f"{k} {v:.2f} s" for k, v in timings.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
