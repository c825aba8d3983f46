"""``rockcat eval`` against human labels: the three formats, the figures, the CLI."""

import json

import numpy as np
import pytest
from PIL import Image

from rockcat.evaluate_labels import score_picture
from rockcat.labels import read_labels
from prefect_server import SERVER

pytestmark = SERVER


def test_binary_ai4mars_and_marsscapes_labels_read(tmp_path):
    m = np.zeros((20, 30), np.uint8)
    m[5:10, 5:10] = 255
    Image.fromarray(m).save(tmp_path / "mask_pic.png")
    lab = read_labels(tmp_path / "mask_pic.png")
    assert lab.name == "pic" and lab.format == "binary" and lab.rock.sum() == 25 and lab.labelled.all()
    a = np.zeros((20, 30), np.uint8)
    a[:5] = 255  # unlabelled
    a[5:10, :10] = 3  # big rock
    a[10:, :] = 1  # bedrock
    a[15:, :] = 2  # sand
    Image.fromarray(a).save(tmp_path / "nla.png")
    lab = read_labels(tmp_path / "nla.png")
    assert lab.format == "ai4mars" and lab.rock.sum() == 50 and (~lab.labelled).sum() == 150
    assert lab.terrain.sum() == 5 * 30 + 5 * 20  # sand and the soil (0) left of the rock rows
    c = np.zeros((20, 30, 3), np.uint8)
    c[:, :] = (0, 0, 255)  # soil
    c[:4] = (34, 56, 19)  # sky
    c[8:12, 8:12] = (255, 255, 0)  # rock
    c[15:, :10] = (255, 0, 0)  # gravel: labelled, neither rock nor terrain
    c[15:, 20:] = (0, 0, 0)  # unknown
    Image.fromarray(c).save(tmp_path / "12_1_color.png")
    lab = read_labels(tmp_path / "12_1_color.png")
    assert lab.name == "12_1" and lab.format == "marsscapes"
    assert lab.rock.sum() == 16 and lab.sky.sum() == 120 and (~lab.labelled).sum() == 50
    assert not lab.terrain[15:, :10].any() and lab.labelled[15:, :10].all()


def test_figures_of_one_picture(tmp_path):
    a = np.zeros((100, 100), np.uint8)
    a[10:30, 10:30] = 3  # rock 1: 400 px
    a[60:80, 60:80] = 3  # rock 2: 400 px
    a[:, 95:] = 255
    Image.fromarray(a).save(tmp_path / "p.png")
    lab = read_labels(tmp_path / "p.png")
    det = np.zeros((100, 100), np.int32)
    det[10:30, 10:20] = 1  # half of rock 1: found
    det[60:65, 60:80] = 2  # a quarter of rock 2: not found
    det[40:50, 40:50] = 3  # on soil far from both rocks
    det[:, 96:] = 4  # on unlabelled pixels only: not judged
    r = score_picture(det, lab, near_px=5).report()
    assert r["pixel_precision"] == pytest.approx(300 / 400)
    assert r["pixel_recall"] == pytest.approx(300 / 800)
    assert r["pixel_iou"] == pytest.approx(300 / 900)
    assert r["rock_recall"] == 0.5 and r["rocks"] == 2
    assert r["detections"] == 3 and r["rock_precision"] == pytest.approx(2 / 3)
    assert r["terrain_share"] == pytest.approx(100 / 400) == r["far_terrain_share"]


@pytest.mark.slow
def test_eval_cli_on_a_catalogued_picture(tmp_path, capsys):
    """Pictures through ``rockcat run`` (the image source), scored by ``rockcat eval``."""
    import sys

    sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
    from test_rock_pixels import _picture

    from rockcat.cli import main
    from rockcat.workflows.flow import reprocess

    arch = tmp_path / "pics"
    arch.mkdir()
    labels = tmp_path / "labels"
    labels.mkdir()
    img, truth = _picture()
    Image.fromarray(img.astype(np.uint8)).save(arch / "scene1.png")
    Image.fromarray((truth * 255).astype(np.uint8)).save(labels / "scene1_mask.png")
    s = reprocess(roots=[str(arch)], catalog=str(tmp_path / "cat"), workers=0)
    assert s["ok"] == 1
    assert main(["eval", str(tmp_path / "cat"), str(labels), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["pictures"][0]["name"] == "scene1" and rep["overall"]["rocks"] == 4
    # a floor that says the picture's rocks were found and scored; a drawn toy is no quality
    # figure (real pictures: tests/test_real_pictures.py, benchmarks/real_pictures.py)
    assert rep["overall"]["rock_recall"] >= 0.75 and rep["overall"]["pixel_f1"] > 0.4
    assert main(["eval", str(tmp_path / "cat"), str(labels)]) == 0
    assert "binary" in capsys.readouterr().out
