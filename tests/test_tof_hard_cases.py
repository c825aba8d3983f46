"""The hard cases of issue #33, one boulder each on a plain pile face, through the whole
TOF pipeline (tests/hard_cases.py): what part of it is visible, and the range noise at
its distance, decide what is found and which dimensions are lower bounds."""

import numpy as np
import pytest

from rockcat.config import resolve
from rockcat.plugins.sources import tof
from rockcat.process import run_pipeline
from rockcat.scan import list_files
from tests.hard_cases import boulder, pile_face, sensor_at, write_case
from tests.test_tof_pipeline import _iou


def _run(tmp_path, face, solid, sensor):
    """Return (the truth boulder, the detection matching it best, its IoU)."""
    truth = write_case(tmp_path, 1, face, [solid], *sensor)
    (scene,) = tof.scan(tmp_path / "archive", list_files(tmp_path / "archive"))
    state, _ = run_pipeline(scene, resolve({}))
    tb = truth["boulders"][0]
    ious = [_iou(tb["point_indices"], np.asarray(p).tolist()) for p in state["point_indices"].values]
    if not ious or max(ious) == 0:
        return tb, None, 0.0
    at = int(np.argmax(ious))
    det = {v: state[v].values[at] for v in (
        "length_m", "width_m", "height_m", "occluded", "lower_bounds", "depth_dimension", "range_m")}
    return tb, det, ious[at]


@pytest.fixture(scope="module")
def face():
    return pile_face()


@pytest.mark.slow
def test_a_nearly_flush_boulder_is_found_by_what_rises(tmp_path, face):
    """Sunk to 55 % of its height (the eval's "nearly flush": > 45 %), 0.23 m of a 0.8 m
    boulder shows: its rise over the pile around it, not its score alone, admits it."""
    tb, det, iou = _run(tmp_path, face, boulder(face[3], 0.0, 1.5, (0.8, 0.7, 0.5), 0.55),
                        sensor_at(3.0, 2.2, (0, 1.5, -1.0)))
    assert tb["flush"] and iou >= 0.5 and not det["occluded"]


@pytest.mark.slow
def test_a_boulder_behind_the_crest_is_found_and_its_hidden_part_flagged(tmp_path):
    """Behind the crest of the pile, the crest hides the boulder's foot: what shows is its
    top, and the catalogue says the silhouette's dimensions are lower bounds."""
    crest = pile_face(crest_m=1.2)
    tb, det, iou = _run(tmp_path, crest, boulder(crest[3], 0.0, 2.05, (0.8, 0.7, 0.6), 0.2),
                        sensor_at(3.0, 1.6, (0, 1.8, -1.1)))
    assert tb["visible_points"] < 0.8 * tb["pixels_alone"]  # the crest hides part of it
    assert iou >= 0.5 and det["occluded"]
    bounds = det["lower_bounds"].split(",")
    assert len(bounds) == 2 and det["depth_dimension"] not in bounds


@pytest.mark.slow
@pytest.mark.parametrize("dims", [(0.7, 0.6, 0.45), (0.9, 0.8, 0.6)])
def test_a_far_boulder_is_found_at_7_5_m(tmp_path, face, dims):
    """At 7.5 m an SR4030 pixel spans 3.2 cm and the range noise is 1.4 cm: it would tilt
    the 0.07 m crease normals by 6 degrees and read as creases over a third of a smooth
    boulder, so there the crease normals are the 0.1 m ones (``crease_noise_tilt_deg``).
    Until mm-preprocess 1.7 the 0.9 m boulder read 0.35 and was rejected."""
    tb, det, iou = _run(tmp_path, face, boulder(face[3], 0.0, 3.0, dims, 0.3), sensor_at(4.5, 2.2, (0, 3.0, -2.0)))
    assert tb["range_m"] > 7.3 and iou >= 0.5 and not det["occluded"]


@pytest.mark.slow
def test_a_slab_seen_end_on_is_found_and_its_hidden_length_flagged(tmp_path, face):
    """A 1.0 x 0.7 x 0.15 m slab on edge, its length along the line of sight: the sensor
    sees its end and its top edge, 143 pixels. Its silhouette is a strip (0.12 m by
    0.47 m), so the depth along the line of sight is flagged a lower bound."""
    end_on = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float)  # own axes -> world y, z, x
    tb, det, iou = _run(tmp_path, face, boulder(face[3], 0.0, 1.5, (1.0, 0.7, 0.15), 0.3, end_on),
                        sensor_at(3.0, 2.2, (0, 1.5, -1.0)))
    assert iou >= 0.5
    assert det["lower_bounds"] == det["depth_dimension"]


@pytest.mark.slow
def test_the_loaders_bucket_in_view_is_no_boulder(tmp_path):
    """A drawpoint frame seen from a loader with its bucket across the bottom of the view
    (4,215 pixels): the bucket's flat steel faces score no oversize, and no detection lies
    on it."""
    import json

    from rockcat.synth.tof_archive import write_tof

    write_tof(tmp_path, seed=100004, pile="drawpoint")
    truth = json.loads(next((tmp_path / "truth" / "tof").glob("*.json")).read_text())
    bucket = set(truth["not_pile"]["machine"])
    assert len(bucket) > 1000
    (scene,) = tof.scan(tmp_path / "archive", list_files(tmp_path / "archive"))
    state, _ = run_pipeline(scene, resolve({}))
    assert state.sizes.get("rock", 0) >= 1
    for idx in state["point_indices"].values:
        assert len(set(np.asarray(idx).tolist()) & bucket) <= 0.2 * len(idx)
