"""The TOF pipeline on synthetic captures: boulders found, the intensity test."""

import json

import numpy as np
import pytest

from rockcat.config import resolve
from rockcat.plugins.sources import tof
from rockcat.process import run_pipeline
from rockcat.scan import list_files
from rockcat.synth.tof_archive import write_tof

pytestmark = pytest.mark.slow  # runs whole synthetic scenes or frames


def _iou(a, b):
    a, b = set(a), set(b)
    return len(a & b) / max(len(a | b), 1)


@pytest.fixture(scope="module")
def mound_frames(tmp_path_factory):
    """Frames that hold a low-reflectivity, boulder-shaped dirt mound."""
    from rockcat.synth import tof as tofsynth

    out = tmp_path_factory.mktemp("tof")
    frames = []
    seed = 0
    while len(frames) < 2 and seed < 40:
        f = tofsynth.render_frame(seed, mound=True)
        m = [b for b in f.boulders if b["mound"]][0]
        if len(m["point_indices"]) > 300:
            write_tof(out, seed)
            frames.append(seed)
        seed += 1
    scenes = sorted(tof.scan(out / "archive", list_files(out / "archive")), key=lambda s: s.scene_id)
    truths = {json.loads(p.read_text())["scene_id"]: json.loads(p.read_text()) for p in (out / "truth" / "tof").glob("*.json")}
    return [(s, truths[s.scene_id]) for s in scenes]


def _found(state, truth):
    dets = [np.asarray(p) for p in state["point_indices"].values]
    return {b["id"]: max((_iou(b["point_indices"], d) for d in dets), default=0) >= 0.5 for b in truth["boulders"]}


def test_intensity_test_drops_the_mound_and_keeps_the_boulders(mound_frames):
    off = resolve({})
    on = resolve({"tof": {"classify": {"intensity_test": True}}})
    mound_seen_off = 0
    for scene, truth in mound_frames:
        f_off = _found(run_pipeline(scene, off)[0], truth)
        f_on = _found(run_pipeline(scene, on)[0], truth)
        mound = [b["id"] for b in truth["boulders"] if b["mound"]][0]
        mound_seen_off += f_off[mound]
        assert not f_on[mound]
        rocks = [b["id"] for b in truth["boulders"] if not b["mound"]]
        assert all(f_on[r] for r in rocks if f_off[r]), (f_off, f_on)
    assert mound_seen_off >= 1  # without the test the mound does pass as a boulder


def test_rows_have_point_indices_into_the_raw_frame(mound_frames):
    scene, truth = mound_frames[0]
    state, _ = run_pipeline(scene, resolve({}))
    assert state.sizes["rock"] >= 1
    for idx, n in zip(state["point_indices"].values, state["area_px"].values):
        assert len(idx) == n and idx.min() >= 0 and idx.max() < 176 * 144
    assert np.all(state["length_m"].values >= state["width_m"].values)
    assert np.all(state["width_m"].values >= state["height_m"].values)
    assert np.all(state["volume_m3"].values > 0)
    for idx, cut in zip(state["point_indices"].values, state["at_image_border"].values):
        r, c = np.asarray(idx) // 176, np.asarray(idx) % 176
        assert cut == bool(np.isin(r, (0, 143)).any() or np.isin(c, (0, 175)).any())


def test_boulders_are_placed_in_the_capture_world_frame(mound_frames):
    from rockcat.catalog.rows import rocks_table

    for scene, truth in mound_frames:
        state, _ = run_pipeline(scene, resolve({}))
        rows = rocks_table(state, scene, "h", "r").to_pandas()
        assert (rows.frame == "SENSOR_FRAME").all() and (rows.site_frame == "WORLD_FRAME").all()
        s2w = np.asarray(scene.meta["sensor_to_world"])
        world = rows[["x_m", "y_m", "z_m"]].to_numpy() @ s2w[:3, :3].T + s2w[:3, 3]
        assert np.allclose(rows[["site_x_m", "site_y_m", "site_z_m"]].to_numpy(), world)
        # the pile stands on the ground Z = 0 (Z down): every boulder lies above it, within
        # the heap's height, and within the heap's radius of its axis
        assert np.all(rows.site_z_m < 0.05) and np.all(rows.site_z_m > -truth["heap_height_m"] - 0.7)
        assert np.all(np.hypot(rows.site_x_m, rows.site_y_m) < truth["heap_radius_m"] + 0.6)
