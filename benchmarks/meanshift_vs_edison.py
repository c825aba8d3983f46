"""Mean shift: rockcat against EDISON (pymeanshift) on the real Navcam images.

Both get the same 8-bit images (0.5-99.5 percentile stretch) and EDISON's parameters
(spatial radius 7, range radius 6.5, minimum region 50, high speed-up). EDISON runs in
its own virtualenv (.bench/edison, see benchmarks/README.md) from this same run.
Prints per image: seconds, ratio rockcat/EDISON, region counts, and the adjusted Rand
index (ARI) between the two partitions.

    .venv/bin/python benchmarks/meanshift_vs_edison.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pdr

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data" / "mer"
EDISON = REPO / ".bench" / "edison" / "bin" / "python"


def stretch8(dn: np.ndarray) -> np.ndarray:
    lo, hi = np.percentile(dn, [0.5, 99.5])
    return np.clip(np.round((dn - lo) / (hi - lo) * 255), 0, 255).astype(np.uint8)


def ari(a: np.ndarray, b: np.ndarray) -> float:
    """Adjusted Rand index of two label images (Hubert & Arabie 1985)."""
    a = np.unique(a.ravel(), return_inverse=True)[1]
    b = np.unique(b.ravel(), return_inverse=True)[1]
    n = a.size
    cont = np.bincount(a * (b.max() + 1) + b).astype(np.float64)
    comb = lambda x: x * (x - 1) / 2  # noqa: E731
    s_ij = comb(cont).sum()
    s_a = comb(np.bincount(a).astype(np.float64)).sum()
    s_b = comb(np.bincount(b).astype(np.float64)).sum()
    expected = s_a * s_b / comb(float(n))
    return float((s_ij - expected) / (0.5 * (s_a + s_b) - expected))


def boundary_f(a: np.ndarray, b: np.ndarray, tol: int = 2) -> float:
    """Boundary F-measure: boundary pixels of each partition within ``tol`` px of the other's."""
    from scipy import ndimage as ndi

    def edges(l):
        e = np.zeros(l.shape, bool)
        e[:, 1:] |= l[:, 1:] != l[:, :-1]
        e[1:, :] |= l[1:, :] != l[:-1, :]
        return e

    ea, eb = edges(a), edges(b)
    da = ndi.distance_transform_edt(~ea)
    db = ndi.distance_transform_edt(~eb)
    p = (db[ea] <= tol).mean() if ea.any() else 1.0
    r = (da[eb] <= tol).mean() if eb.any() else 1.0
    return float(2 * p * r / (p + r)) if p + r else 0.0


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3, help="rockcat timings per image (median)")
    ap.add_argument("--no-edison", action="store_true")
    args = ap.parse_args()
    from rockcat.plugins.rover.meanshift import segment

    files = sorted(DATA.glob("*.IMG"))
    if not files:
        print(f"no images in {DATA}")
        return 1
    segment(np.zeros((64, 64), np.uint8))  # compile once (cached afterwards)
    print(f"{'image':30s} {'rockcat s':>9s} {'EDISON s':>9s} {'ratio':>6s} {'regions':>8s} {'EDISON':>7s} {'diff':>6s} {'ARI':>6s} {'BF':>5s}")
    with tempfile.TemporaryDirectory() as d:
        for f in files:
            img = stretch8(pdr.read(str(f))["IMAGE"].astype(np.float64))
            times = []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                ours = segment(img)
                times.append(time.perf_counter() - t0)
            t_ours = float(np.median(times))
            n_ours = int(ours.max()) + 1
            line = f"{f.stem:30s} {t_ours:9.2f}"
            if not args.no_edison and EDISON.exists():
                np.save(Path(d) / "in.npy", img)
                out = subprocess.run([str(EDISON), str(Path(__file__).with_name("_edison_worker.py")),
                                      str(Path(d) / "in.npy"), str(Path(d) / "out.npy")],
                                     capture_output=True, text=True, check=True)
                t_ed, n_ed = out.stdout.split()
                t_ed, n_ed = float(t_ed), int(n_ed)
                theirs = np.load(Path(d) / "out.npy")
                line += (f" {t_ed:9.2f} {t_ours / t_ed:6.3f} {n_ours:8d} {n_ed:7d} {(n_ours - n_ed) / n_ed:+6.1%} "
                         f"{ari(ours, theirs):6.3f} {boundary_f(ours, theirs):5.2f}")
            else:
                line += f" {'-':>9s} {'-':>6s} {n_ours:8d}"
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
