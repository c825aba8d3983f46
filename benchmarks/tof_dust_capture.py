"""Drawpoint boulders under a dense dust cloud: one frame against a several-frame capture
merged per pixel (the ``tof-capture`` source), and the frame without dust, in one run.

    .venv/bin/python benchmarks/tof_dust_capture.py [--seed 100] [--frames 12] [--copies 5] [--core 0.6]

Each of ``--frames`` drawpoint views (``rockcat synth`` seeds ``seed * 1000 + i``, no
other site effect) is written as a capture of ``--copies`` frames, the dust drawn afresh
in each (``--core``: the chance that a ray through a cloud's core returns from the dust),
and run three ways: the first dusty frame alone (``tof`` source), the capture merged
(``tof-capture``), and the view without dust. Printed: boulders (>= 0.4 m, >= 30 %
exposed, >= 20 pixels of the clean view) matched at IoU >= 0.5, per view and in all.
Temporary files only.
"""

from __future__ import annotations

import argparse
import copy
import json
import tempfile
from pathlib import Path

import numpy as np

from rockcat.config import resolve
from rockcat.evaluate_tof import in_domain
from rockcat.plugin import sources
from rockcat.process import run_pipeline
from rockcat.scan import scan_roots
from rockcat.synth.tof_archive import write_frame, write_pcd
from rockcat.synth.tof_drawpoint import render_drawpoint_frame
from rockcat.synth.tof_site import apply_site_effects


def _found(state, truth) -> list[bool]:
    """For each boulder of the truth's domain, whether a detection matches it."""
    dets = [set(np.asarray(p).tolist()) for p in state["point_indices"].values] if "point_indices" in state else []
    out = []
    for b in truth["boulders"]:
        if b["mound"] or not in_domain(b):
            continue
        s = set(b["point_indices"])
        out.append(max((len(s & d) / len(s | d) for d in dets), default=0.0) >= 0.5)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=100)
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--copies", type=int, default=5)
    ap.add_argument("--core", type=float, default=0.6)
    a = ap.parse_args()
    cfg = resolve({})
    hits: dict[str, list[bool]] = {"one dusty frame": [], f"{a.copies}-frame capture": [], "no dust": []}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(a.frames):
            seed = a.seed * 1000 + i
            clean = render_drawpoint_frame(seed)
            out = Path(tmp) / str(i)
            write_frame(out, copy.deepcopy(clean), seed, "drawpoint")
            truth = json.loads(next((out / "truth" / "tof").glob("*.json")).read_text())
            cap = next((out / "archive" / "tof").glob("*/*"))
            clear = Path(tmp) / f"{i}-clear"
            (clear / cap.name).mkdir(parents=True)
            (clear / cap.name / "capture.json").write_text((cap / "capture.json").read_text())
            (cap / "frame_0000.pcd").rename(clear / cap.name / "frame_0000.pcd")
            for k in range(a.copies):
                f = apply_site_effects(copy.deepcopy(clean), ("dust",), seed * 10 + k, dust_return=(a.core, a.core))
                write_pcd(cap / f"frame_{k:04d}.pcd", f.xyz, f.intensity)
            runs = (("one dusty frame", out / "archive", "tof"), (f"{a.copies}-frame capture", out / "archive", "tof-capture"),
                    ("no dust", clear, "tof"))
            for key, root, src in runs:
                scene = scan_roots([root], {src: sources()[src]}).scenes[0]  # frame_0000 for "tof"
                hits[key] += _found(run_pipeline(scene, cfg)[0], truth)
            print(f"view {i + 1}/{a.frames}: " + ", ".join(f"{k} {sum(v)}" for k, v in hits.items())
                  + f" of {len(hits['no dust'])}", flush=True)
    print("boulders found: " + "; ".join(f"{k} {sum(v)} of {len(v)} ({sum(v) / max(len(v), 1):.2f})"
                                         for k, v in hits.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
