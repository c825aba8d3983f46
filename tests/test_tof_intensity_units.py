"""The TOF intensity filter in other sensor units: the paper's 500 is in the SR4030's
amplitude units; a frame whose median return is under it (8-bit, normalised 0-1) gets
the relative rule, finds the same boulders and says so in its notes."""

from dataclasses import replace

import numpy as np
import pytest

from rockcat.config import resolve
from rockcat.plugins.sources import tof
from rockcat.plugins.sources.tof import _read_points
from rockcat.plugins.tof.preprocess import PreprocessParams, intensity_threshold
from rockcat.process import run_pipeline
from rockcat.scan import list_files
from rockcat.synth.tof_archive import write_pcd, write_tof


def test_sr4030_units_keep_the_papers_filter():
    inten = np.linspace(100.0, 5000.0, 1000)  # median 2550: the paper's units
    assert intensity_threshold(inten, PreprocessParams()) == (500.0, None)


def test_other_units_get_a_tenth_of_the_median_and_a_note():
    inten = np.linspace(0.0, 1.0, 1001)  # normalised: median 0.5
    threshold, note = intensity_threshold(inten, PreprocessParams())
    assert threshold == pytest.approx(0.05)
    assert "other units" in note and "0.05" in note


def test_a_rule_named_in_the_config_is_kept_without_a_note():
    dim = np.linspace(0.0, 255.0, 256)
    assert intensity_threshold(dim, PreprocessParams(intensity_rule="absolute")) == (500.0, None)
    bright = np.linspace(1000.0, 3000.0, 101)
    assert intensity_threshold(bright, PreprocessParams(intensity_rule="relative")) == (pytest.approx(200.0), None)


@pytest.fixture(scope="module")
def frame(tmp_path_factory):
    out = tmp_path_factory.mktemp("tof")
    write_tof(out, 5)
    arch = out / "archive"
    (scene,) = tof.scan(arch, list_files(arch))
    base, _ = run_pipeline(scene, resolve({}))
    return out, scene, base


def _iou(a, b):
    a, b = set(a.tolist()), set(b.tolist())
    return len(a & b) / max(len(a | b), 1)


@pytest.mark.slow
@pytest.mark.parametrize("units, rescale", [("8-bit", lambda i: np.minimum(np.round(i / 40.0), 255.0)),
                                             ("0-1", lambda i: i / 1.0e5)])
def test_a_frame_in_other_units_finds_the_same_boulders(frame, units, rescale):
    out, scene, base = frame
    config = resolve({})
    assert "notes" not in base.attrs or not base.attrs["notes"]
    xyz, inten, w, h = _read_points(scene.path(0))
    other = out / f"other-{units}.pcd"
    write_pcd(other, xyz.reshape(h, w, 3), rescale(inten).reshape(h, w))
    state, _ = run_pipeline(replace(scene, root=str(out), paths=(other.name,)), config)
    found = [np.asarray(p) for p in state["point_indices"].values]
    expected = [np.asarray(p) for p in base["point_indices"].values]
    assert len(expected) >= 3
    assert all(max(_iou(e, f) for f in found) >= 0.5 for e in expected)  # every detection found again
    # and no other oversize boulder: the filter's other threshold may let a fragment
    # under 0.4 m through (one of 0.36 m in 8-bit units), not a boulder
    oversize = [f for f, length in zip(found, state["length_m"].values) if length >= 0.4]
    assert all(max(_iou(f, e) for e in expected) >= 0.5 for f in oversize)
    (note,) = state.attrs["notes"]
    assert note.startswith("intensity: median return") and "other units" in note
    # the absolute rule, named explicitly, refuses the frame and says what to set
    strict = resolve({"tof": {"preprocess": {"intensity_rule": "absolute"}}})
    from rockcat.errors import InputError

    with pytest.raises(InputError, match="intensity_rule"):
        run_pipeline(replace(scene, root=str(out), paths=(other.name,)), strict)
