"""A TOF frame in ROS body axes (REP 103: x forward, y left, z up), as many drivers
publish clouds, without a capture.json: the source takes +z as the level sensor's up
and says so, and the unorganized frame's border is read from y/x and z/x (the
boulders found: tests/test_tof_axes.py)."""

import json

import numpy as np
import pytest

from rockcat.plugins.sources import tof
from rockcat.plugins.tof.axes import forward_axis
from rockcat.plugins.tof.frame_border import view_border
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
