"""The second synthetic TOF pile (`--tof-pile fragments`): a muck pile deposited fragment by fragment."""

import json

import numpy as np
import pytest

from rockcat.synth.tof_fragments import render_fragment_frame

pytestmark = pytest.mark.slow  # runs whole synthetic scenes or frames


@pytest.fixture(scope="module")
def frames():
    return {s: render_fragment_frame(s) for s in (1, 2)}


def _domain(frame):
    return [b for b in frame.boulders if not b["mound"] and b["dims_m"][0] >= 0.4
            and b["exposed_fraction"] >= 0.3 and b["visible_points"] >= 20]


def test_a_fragment_pile_is_deterministic_and_its_truth_is_its_pixels(frames):
    a, b = frames[1], render_fragment_frame(1)
    assert np.array_equal(a.xyz, b.xyz, equal_nan=True) and np.array_equal(a.instance, b.instance)
    assert a.xyz.shape == (144, 176, 3) and a.info["fragments"] > 500  # a pile of fragments, not a heap
    flat = a.instance.ravel()
    for rec in a.boulders:
        assert np.array_equal(np.flatnonzero(flat == rec["id"]), rec["point_indices"])
        assert 0 < rec["exposed_fraction"] <= 1 and rec["visible_points"] <= rec["pixels_alone"]
    # most returns are on fragments, not on the fines between them
    on_rock = np.isin(a.instance, [r["id"] for r in a.boulders]).mean()
    assert on_rock > 0.3, on_rock


def test_a_fragment_pile_has_oversize_boulders_among_many_smaller_fragments(frames):
    big = [len(_domain(f)) for f in frames.values()]
    assert all(n >= 1 for n in big) and sum(big) >= 3, big
    for f in frames.values():
        medium = [r for r in f.boulders if 0.15 <= r["diameter_m"] < 0.4 and r["visible_points"] >= 20]
        assert len(medium) > 3 * len(_domain(f))  # oversize ones are the exception
        # the sensor frame: points ahead of the sensor, 1-10 m away
        rng = np.linalg.norm(f.xyz.reshape(-1, 3), axis=1)
        assert 1.0 < np.nanmedian(rng) < 10.0


def test_the_cli_writes_a_fragment_pile_with_its_truth(tmp_path):
    from rockcat.cli import main

    assert main(["synth", str(tmp_path), "--rover", "0", "--tof", "1", "--seed", "2", "--tof-pile", "fragments",
                 "--tof-pixels", "88x72"]) == 0
    truth = json.loads(next((tmp_path / "truth" / "tof").glob("*.json")).read_text())
    assert truth["pile"] == "fragments" and truth["fragments"] > 500
    assert truth["width"] == 88 and next(tmp_path.rglob("frame_0000.pcd")).stat().st_size > 88 * 72 * 16
