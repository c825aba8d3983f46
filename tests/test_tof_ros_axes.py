"""A TOF frame in ROS body axes (REP 103: x forward, y left, z up), as many drivers
publish clouds, without a capture.json: the source takes +z as the level sensor's up
and says so, the unorganized frame's border is read from y/x and z/x, and the
pipeline finds the boulders it finds in the same frame in the optical axes."""

import json

import numpy as np
import pytest

from rockcat.config import resolve
from rockcat.plugins.sources import tof
from rockcat.plugins.tof.axes import forward_axis
from rockcat.plugins.tof.frame_border import view_border
from rockcat.process import run_pipeline
from rockcat.scan import list_files
from rockcat.synth.tof import render_frame
from rockcat.synth.tof_archive import write_pcd

# optical (x right, y down, z forward) -> body (x forward, y left, z up)
OPTICAL_TO_BODY = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def _scene(root):
    (scene,) = tof.scan(root, list_files(root))
    return scene


@pytest.fixture(scope="module")
def frame():
    return render_frame(4)


def test_forward_axis_of_each_convention(frame):
    xyz = frame.xyz.reshape(-1, 3)
    xyz = xyz[np.isfinite(xyz).all(axis=1)]
    assert forward_axis(xyz) == (2, 1.0)
    assert forward_axis(xyz @ np.diag([1.0, -1.0, -1.0])) == (2, -1.0)
    assert forward_axis(xyz @ OPTICAL_TO_BODY.T) == (0, 1.0)


def test_body_axes_give_the_same_view_border(frame):
    xyz = frame.xyz.reshape(-1, 3)
    xyz = xyz[np.isfinite(xyz).all(axis=1)]
    border = view_border(xyz)
    assert border.any()
    assert np.array_equal(view_border(xyz @ OPTICAL_TO_BODY.T), border)


def test_a_frame_in_body_axes_loads_with_z_up(tmp_path, frame):
    write_pcd(tmp_path / "cv" / "pit" / "20260101T000000Z" / "f.pcd", frame.xyz, frame.intensity)
    write_pcd(tmp_path / "ros" / "pit" / "20260101T000000Z" / "f.pcd", frame.xyz @ OPTICAL_TO_BODY.T, frame.intensity)
    cv, ros = tof.load(_scene(tmp_path / "cv")), tof.load(_scene(tmp_path / "ros"))
    up_cv, up_ros = np.asarray(json.loads(cv.attrs["up"])), np.asarray(json.loads(ros.attrs["up"]))
    assert up_ros[2] > 0.7
    np.testing.assert_allclose(up_ros, OPTICAL_TO_BODY @ up_cv, atol=1e-6)
    assert any("ROS body axes" in n for n in ros.attrs["notes"])


@pytest.mark.slow
@pytest.mark.parametrize("organized", [True, False])
def test_a_frame_in_body_axes_finds_the_same_boulders(tmp_path, frame, organized):
    xyz = frame.xyz if organized else frame.xyz.reshape(1, -1, 3)
    inten = frame.intensity if organized else frame.intensity.reshape(1, -1)
    write_pcd(tmp_path / "cv" / "pit" / "20260101T000000Z" / "f.pcd", xyz, inten)
    write_pcd(tmp_path / "ros" / "pit" / "20260101T000000Z" / "f.pcd", xyz @ OPTICAL_TO_BODY.T, inten)
    config = resolve({})
    cv, _ = run_pipeline(_scene(tmp_path / "cv"), config)
    ros, _ = run_pipeline(_scene(tmp_path / "ros"), config)
    found = lambda s: sorted(tuple(sorted(p.tolist())) for p in s["point_indices"].values)  # noqa: E731
    assert len(found(cv)) >= 3
    assert found(ros) == found(cv)
    np.testing.assert_allclose(ros["length_m"].values, cv["length_m"].values, rtol=1e-3)
