"""Rock detection on the shared real labelled pictures: the paper's image-only rules
against rockcat's pixel model, in one run, through ``rockcat run`` and ``rockcat eval``.

    .venv/bin/python benchmarks/real_pictures.py [--data ../shared/data] [--workers 2] [--keep DIR]

For each set (``ai4mars``: MSL Navcam thumbnails with big-rock labels; ``marsscapes``:
Mastcam panoramas with dense terrain labels) and each method (``paper``: every small
non-shadow mean-shift segment a rock, Di et al.'s rule without XYZ; ``pixels, no gate``:
the pixel model alone; ``pixels``: the default, the pixel model with the context gate),
the pictures are catalogued by ``rockcat run`` with a configuration that sets
``[rover.classify] image_method``, and the catalogue is scored against the labels by
``rockcat eval`` (``rockcat.evaluate_labels``). Printed: pixel precision / recall / F1 /
IoU, rock-level recall / precision / F1, the share of detected pixels on open terrain
and on terrain far from any rock label, the median seconds per picture from the scenes
table, and, for the pixel model, the same figures over the held-out split only (the
pictures ``training/train_rock_pixels.py`` and ``train_rock_context.py`` never trained on).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

SETS = ("ai4mars", "marsscapes")
METHODS = {"paper": 'image_method = "paper"\n',
           "pixels, no gate": 'image_method = "pixels"\npixel_context_gate = 0.0\n',
           "pixels": 'image_method = "pixels"\n'}
COLS = ("pixel_precision", "pixel_recall", "pixel_f1", "pixel_iou", "rock_recall", "rock_precision", "rock_f1",
        "terrain_share", "far_terrain_share")


def rockcat(*args: str) -> str:
    exe = Path(sys.executable).with_name("rockcat")
    done = subprocess.run([str(exe), *args], capture_output=True, text=True)
    if done.returncode not in (0, 1):
        raise SystemExit(f"rockcat {' '.join(args)} failed:\n{done.stderr[-2000:]}")
    return done.stdout


def held_out_report(rep: dict) -> tuple[dict, int]:
    """Return the pooled figures of the held-out pictures of a label report (from the
    per-picture counts it keeps) and their number."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "training"))
    from train_rock_pixels import HOLDOUT, held_out  # noqa: E402

    from rockcat.evaluate_labels import PixelTally

    t, n = PixelTally(), 0
    for p in rep["pictures"]:
        if held_out(p["name"], HOLDOUT):
            t.add(PixelTally(**p["counts"]))
            n += 1
    return t.report(), n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path("../shared/data"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--keep", type=Path, default=None, help="keep the catalogues here")
    a = ap.parse_args()
    work = a.keep or Path(tempfile.mkdtemp(prefix="rockcat-real-"))
    work.mkdir(parents=True, exist_ok=True)
    rows = []
    for s in SETS:
        images = a.data / s / "images"
        if not images.is_dir():
            print(f"{images}: absent, skipped")
            continue
        for m, settings in METHODS.items():
            tag = m.replace(", ", "-").replace(" ", "-")
            cfg = work / f"{tag}.toml"
            cfg.write_text("[rover.classify]\n" + settings)
            cat = work / f"{s}-{tag}"
            rockcat("run", str(images), "--catalog", str(cat), "--config", str(cfg), "--workers", str(a.workers))
            rep = json.loads(rockcat("eval", str(cat), str(a.data / s / "labels"), "--json"))
            secs = float(rockcat("query", "--catalog", str(cat), "--csv",
                                 "SELECT median(seconds) AS s FROM scenes WHERE status = 'ok'").split()[1])
            rows.append((s, m, "all", rep["overall"], len(rep["pictures"]), secs))
            if m.startswith("pixels"):
                report, n = held_out_report(rep)
                rows.append((s, m, "held out", report, n, None))
    fmt = lambda v: "-" if v is None else f"{v:.3f}"  # noqa: E731
    print("| set | method | pictures | " + " | ".join(COLS) + " | s / picture |")
    print("|---" * (len(COLS) + 4) + "|")
    for s, m, split, r, n, sec in rows:
        print(f"| {s} | {m} ({split}) | {n} | " + " | ".join(fmt(r[c]) for c in COLS) + f" | {fmt(sec)} |")
    print(f"catalogues in {work}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
