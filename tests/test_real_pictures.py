"""Rocks in real pictures (issue #29): the image path on held-out labelled real pictures.

Pictures of the shared sets that ``training/train_rock_pixels.py`` holds out (it never
trained on them), through the whole rover pipeline as ``rockcat run`` runs it, scored as
``rockcat eval`` scores a catalogue. The full sets' figures are
``benchmarks/real_pictures.py``'s; these are floors under them.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

from rockcat.catalog.rows import rocks_table
from rockcat.config import load_config
from rockcat.evaluate import rasterise
from rockcat.evaluate_labels import PixelTally, score_picture
from rockcat.labels import read_labels
from rockcat.plugin import sources
from rockcat.process import run_pipeline

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "training"))
from train_rock_pixels import HOLDOUT, held_out  # noqa: E402

pytestmark = [pytest.mark.slow, pytest.mark.realdata]


def _score(pictures: list[tuple[Path, Path]], config) -> PixelTally:
    src = sources()["image"]
    total = PixelTally()
    for pic, lab in pictures:
        scene = next(iter(src.scan(pic.parent, [pic])))
        state, _ = run_pipeline(scene, config)
        rocks = rocks_table(state, scene, "test", "test").to_pandas()
        labels = read_labels(lab)
        total.add(score_picture(rasterise(rocks, labels.rock.shape), labels, near_px=16))
    return total


def _config(tmp_path: Path, method: str):
    f = tmp_path / f"{method}.toml"
    f.write_text(f'[rover.classify]\nimage_method = "{method}"\n')
    return load_config(f)


def test_big_rocks_of_held_out_navcam_pictures(shared_data, tmp_path):
    pics = []
    for lab in sorted((shared_data / "ai4mars" / "labels").glob("*.png")):
        if held_out(lab.stem, HOLDOUT) and (read_labels(lab).rock.sum() >= 300):
            pics.append((shared_data / "ai4mars" / "images" / f"{lab.stem}.jpg", lab))
    pics = pics[:40]
    assert len(pics) == 40
    ours = _score(pics, _config(tmp_path, "pixels")).report()
    paper = _score(pics, _config(tmp_path, "paper")).report()
    assert ours["rock_recall"] >= 0.7
    assert ours["pixel_iou"] >= 2 * paper["pixel_iou"]
    assert ours["terrain_share"] < paper["terrain_share"]


def test_rock_areas_of_held_out_mastcam_panoramas(shared_data, tmp_path):
    pics = [(shared_data / "marsscapes" / "images" / f"{lab.stem[:-6]}.jpg", lab)
            for lab in sorted((shared_data / "marsscapes" / "labels").glob("*_color.png"))
            if held_out(lab.stem[:-6], HOLDOUT)][:3]
    assert len(pics) == 3
    ours = _score(pics, _config(tmp_path, "pixels")).report()
    paper = _score(pics, _config(tmp_path, "paper")).report()
    assert ours["pixel_recall"] >= 0.4
    assert ours["pixel_precision"] >= 2 * paper["pixel_precision"]
    assert ours["far_terrain_share"] < paper["far_terrain_share"]
