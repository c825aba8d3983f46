"""Robustness sets: the synthetic archive with another stereo noise or another TOF sensor."""

import pytest
import json

import numpy as np

from rockcat.plugins.sources.tof import read_pcd_header
from rockcat.synth.rover import render
from rockcat.synth.tof import render_frame

pytestmark = pytest.mark.slow  # runs whole synthetic scenes or frames


def test_stereo_noise_scales_the_range_error():
    exact = render(3, size=128, stereo_noise=0.0)
    err = {k: np.nanmedian(np.linalg.norm(render(3, size=128, stereo_noise=k).xyz - exact.xyz, axis=-1))
           for k in (0.0005, 0.001)}
    assert err[0.0005] > 0
    assert np.isclose(err[0.001], 2 * err[0.0005], rtol=1e-3)  # sigma = k r^2, same noise field


def test_another_tof_sensor_sees_the_same_pile():
    base = render_frame(5)
    fine = render_frame(5, pixels=(352, 288))
    assert fine.xyz.shape == (288, 352, 3) and fine.instance.shape == (288, 352)
    # the same boulders, seen by four times the pixels
    seen = [b["id"] for b in base.boulders if b["visible_points"] > 50]
    for b in seen:
        ratio = fine.boulders[b - 1]["visible_points"] / base.boulders[b - 1]["visible_points"]
        assert 3.0 < ratio < 5.0, (b, ratio)
    noisy = render_frame(5, noise_scale=2.0)
    ok = np.isfinite(base.xyz[..., 2]) & np.isfinite(noisy.xyz[..., 2]) & (base.instance > 0) & (noisy.instance > 0)
    d = np.abs(noisy.xyz[..., 2] - base.xyz[..., 2])[ok]
    assert 0.005 < np.median(d) < 0.05  # about the SR4030-like noise again (~1 cm at 4 m)


def test_a_wider_field_of_view_spreads_the_same_pixels_wider():
    from rockcat.plugins.tof.pixel_grid import pixel_pitch_rad

    base, wide = render_frame(5), render_frame(5, fov=(70.0, 55.0))
    assert wide.info["fov_deg"] == [70.0, 55.0] and base.info["fov_deg"] == [43.6, 34.6]
    pitch = {}
    for name, f in (("base", base), ("wide", wide)):
        ok = np.flatnonzero(np.isfinite(f.xyz.reshape(-1, 3)).all(axis=1))
        pitch[name] = pixel_pitch_rad(f.xyz.reshape(-1, 3)[ok].astype(float), ok, 176, 144)
    assert np.isclose(pitch["base"], np.radians(43.6 / 176), rtol=0.05)
    assert np.isclose(pitch["wide"], np.radians(70.0 / 176), rtol=0.05)
    # the same boulders on about (43.6 x 34.6) / (70 x 55) = 0.39 of the pixels
    seen = [b["id"] for b in base.boulders if b["visible_points"] > 100]
    assert seen
    for b in seen:
        ratio = wide.boulders[b - 1]["visible_points"] / base.boulders[b - 1]["visible_points"]
        assert 0.25 < ratio < 0.55, (b, ratio)


def test_the_sensor_can_stand_farther_from_the_pile():
    near, far = render_frame(5), render_frame(5, distance=(6.5, 6.5))
    assert 3.2 <= near.info["sensor_distance_m"] <= 5.0 and abs(far.info["sensor_distance_m"] - 6.5) < 1e-9
    seen = [b for b in far.boulders if b["visible_points"] > 20]
    assert seen and all(b["range_m"] > 4.0 for b in seen)  # every boulder in the "far" class
    assert np.nanmedian(np.linalg.norm(far.xyz, axis=-1)) > np.nanmedian(np.linalg.norm(near.xyz, axis=-1))


def test_cli_writes_the_sensor_into_capture_and_truth(tmp_path):
    from rockcat.cli import main

    assert main(["synth", str(tmp_path), "--rover", "0", "--tof", "1", "--seed", "4", "--tof-pixels", "88x72",
                 "--tof-noise-scale", "1.5", "--tof-distance", "5.5,6.0", "--tof-fov", "70x55"]) == 0
    cap = json.loads(next(tmp_path.rglob("capture.json")).read_text())
    truth = json.loads(next((tmp_path / "truth" / "tof").glob("*.json")).read_text())
    assert (cap["width"], cap["height"]) == (truth["width"], truth["height"]) == (88, 72)
    assert cap["fov_deg"] == truth["fov_deg"] == [70.0, 55.0]
    assert truth["range_noise_scale"] == 1.5 and 5.5 <= truth["sensor_distance_m"] <= 6.0
    head = read_pcd_header(next(tmp_path.rglob("*.pcd")))
    assert (int(head["WIDTH"][0]), int(head["HEIGHT"][0])) == (88, 72)
