"""Rocks in real pictures (issue #29): the image path on held-out labelled real pictures.

Pictures of the shared sets that ``training/train_rock_pixels.py`` holds out (it never
trained on them), through the whole rover pipeline as ``rockcat run`` runs it, scored as
``rockcat eval`` scores a catalogue. The full sets' figures are
``benchmarks/real_pictures.py``'s; these are floors under them.
"""

import sys
from pathlib import Path

import pytest

from rockcat.catalog.rows import rocks_table
from rockcat.config import load_config
from rockcat.evaluate import rasterise
from rockcat.evaluate_labels import PixelTally, score_picture
from rockcat.labels import read_labels
from rockcat.plugin import sources
from rockcat.process import run_pipeline

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "training"))
from train_rock_pixels import HOLDOUT, held_out, pairs  # noqa: E402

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


def _held_out(data: Path, kind: str) -> list[tuple[Path, Path]]:
    """Return (picture, label) of the held-out pictures of one shared set, in name order."""
    return [(pic, lab) for k, pic, lab in pairs(data) if k == kind and held_out(pic.stem, HOLDOUT)]


def _ours_and_paper(pics: list[tuple[Path, Path]], tmp_path: Path) -> tuple[dict, dict]:
    """Return the figures of the pixel model and of the paper's rule on ``pics``."""
    return (_score(pics, _config(tmp_path, "pixels")).report(), _score(pics, _config(tmp_path, "paper")).report())


def test_big_rocks_of_held_out_navcam_pictures(shared_data, tmp_path):
    pics = [(pic, lab) for pic, lab in _held_out(shared_data, "ai4mars") if read_labels(lab).rock.sum() >= 300][:40]
    assert len(pics) == 40
    ours, paper = _ours_and_paper(pics, tmp_path)
    assert ours["rock_recall"] >= 0.7
    assert ours["pixel_iou"] >= 2 * paper["pixel_iou"]
    assert ours["terrain_share"] < paper["terrain_share"]


def test_rock_areas_of_held_out_mastcam_panoramas(shared_data, tmp_path):
    pics = _held_out(shared_data, "marsscapes")[:3]
    assert len(pics) == 3
    ours, paper = _ours_and_paper(pics, tmp_path)
    assert ours["pixel_recall"] >= 0.4
    assert ours["pixel_precision"] >= 2 * paper["pixel_precision"]
    assert ours["far_terrain_share"] < paper["far_terrain_share"]
