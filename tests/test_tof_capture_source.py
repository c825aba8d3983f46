"""The ``tof-capture`` source: a capture directory of repeated frames is one scene."""

import pytest
import json

import numpy as np

from rockcat.config import resolve
from rockcat.plugin import sources
from rockcat.plugins.sources.tof_capture import merge_frames
from rockcat.process import run_pipeline
from rockcat.scan import scan_roots
from rockcat.synth.tof_archive import write_pcd, write_tof


def _capture(tmp_path, copies=3, seed=2):
    """One synthetic capture with ``copies`` frames: the rendered view plus fresh
    range noise (4 mm) per frame; returns the archive root and the clean frame."""
    info = write_tof(tmp_path, seed)
    cap = next((tmp_path / "archive" / "tof").glob("*/*"))
    clean = cap / "frame_0000.pcd"
    from rockcat.plugins.sources.tof import _read_points

    xyz, inten, w, h = _read_points(clean)
    rng = np.random.default_rng(0)
    clean.unlink()
    for k in range(copies):
        noisy = xyz * (1 + rng.normal(0, 0.004, (len(xyz), 1)) / np.linalg.norm(xyz, axis=1, keepdims=True))
        write_pcd(cap / f"frame_{k:04d}.pcd", noisy.reshape(h, w, 3), inten.reshape(h, w), fmt="binary")
    return tmp_path / "archive", xyz, info


def test_one_scene_per_capture_only_when_enabled(tmp_path):
    root, _, _ = _capture(tmp_path)
    assert "tof-capture" not in resolve({}).source_names  # off unless asked for
    per_frame = scan_roots([root], {"tof": sources()["tof"]}).scenes
    merged = scan_roots([root], {"tof-capture": sources()["tof-capture"]}).scenes
    assert len(per_frame) == 3 and len(merged) == 1
    assert merged[0].meta["frames"] == 3 and len(merged[0].paths) == 4  # frames + capture.json
    assert "tof-capture" in resolve({"sources": {"enabled": ["tof-capture"]}}).source_names


def test_per_pixel_median_cuts_noise_and_keeps_the_organized_frame(tmp_path):
    root, clean, _ = _capture(tmp_path, copies=5)
    scene = scan_roots([root], {"tof-capture": sources()["tof-capture"]}).scenes[0]
    state = sources()["tof-capture"].load(scene)
    assert state.attrs["width"] * state.attrs["height"] == len(clean)
    got = state["xyz"].values
    ref = clean[state["raw_index"].values]
    one = sources()["tof"].load(scan_roots([root], {"tof": sources()["tof"]}).scenes[0])
    one_err = np.median(np.abs(np.linalg.norm(one["xyz"].values, axis=1) - np.linalg.norm(clean[one["raw_index"].values], axis=1)))
    merged_err = np.median(np.abs(np.linalg.norm(got, axis=1) - np.linalg.norm(ref, axis=1)))
    assert merged_err < 0.7 * one_err  # the median of 5 frames: about 0.54 x the noise


def test_flicker_pixels_need_half_the_frames():
    xyz = np.ones((3, 4, 3), np.float32)  # (0, 0, 0) would be no return
    inten = np.ones((3, 4), np.float32)
    xyz[0, 1] = np.nan  # pixel 1: one of three frames without a return: kept
    xyz[:2, 2] = np.nan  # pixel 2: two of three without: dropped
    m, i, w, h = merge_frames([(xyz[k], inten[k], 2, 2) for k in range(3)])
    assert (w, h) == (2, 2) and np.isfinite(m[1]).all() and np.isnan(m[2]).all()


@pytest.mark.slow
def test_a_merged_capture_runs_the_pipeline(tmp_path):
    root, _, info = _capture(tmp_path)
    cfg = resolve({"sources": {"enabled": ["tof-capture"]}})
    scene = scan_roots([root], {"tof-capture": sources()["tof-capture"]}).scenes[0]
    assert scene.source == "tof-capture"  # the run loads it with the merging source
    state, _ = run_pipeline(scene, cfg)
    assert state.attrs["frames_merged"] == 3
    assert state.sizes["rock"] >= 1
    assert json.loads(state.attrs["up"])  # the capture's pose reached the state
