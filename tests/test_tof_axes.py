"""A TOF frame in the OpenGL camera axes (looking along -z, y up) or ROS body axes (x
forward, z up) and without a capture.json: the source turns its up toward +y (+z), says so
in the notes, and the pipeline finds the boulders it finds in the same frame in the
optical axes (z forward, y down)."""

import json

import numpy as np
import pytest

from rockcat.config import resolve
from rockcat.plugins.sources import tof
from rockcat.process import run_pipeline
from rockcat.scan import list_files
from rockcat.synth.tof import render_frame
from rockcat.synth.tof_archive import write_pcd
from tests.test_tof_ros_axes import OPTICAL_TO_BODY

HALF_TURN_ABOUT_X = np.diag([1.0, -1.0, -1.0])


def _scene(root):
    (scene,) = tof.scan(root, list_files(root))
    return scene


def test_negative_z_means_y_up(tmp_path):
    frame = render_frame(4)
    write_pcd(tmp_path / "cv" / "pit" / "20260101T000000Z" / "f.pcd", frame.xyz, frame.intensity)
    write_pcd(tmp_path / "gl" / "pit" / "20260101T000000Z" / "f.pcd", frame.xyz @ HALF_TURN_ABOUT_X, frame.intensity)
    cv, gl = tof.load(_scene(tmp_path / "cv")), tof.load(_scene(tmp_path / "gl"))
    up_cv, up_gl = np.asarray(json.loads(cv.attrs["up"])), np.asarray(json.loads(gl.attrs["up"]))
    assert up_cv[1] < -0.7 and up_gl[1] > 0.7  # near -y, near +y (tests/test_tof_up.py: how near)
    assert np.allclose(up_gl, HALF_TURN_ABOUT_X @ up_cv, atol=1e-6)
    assert not any("OpenGL" in n for n in cv.attrs["notes"])
    assert "OpenGL" in gl.attrs["notes"][0]


@pytest.mark.slow
@pytest.mark.parametrize(("turn", "organized"), [(HALF_TURN_ABOUT_X, True), (OPTICAL_TO_BODY, True),
                                                 (OPTICAL_TO_BODY, False)], ids=["opengl", "ros", "ros-unorganized"])
def test_a_frame_in_other_axes_finds_the_same_boulders(tmp_path, turn, organized):
    """OpenGL axes, and ROS body axes (tests/test_tof_ros_axes.py), organized and not."""
    frame = render_frame(4)
    xyz = frame.xyz if organized else frame.xyz.reshape(1, -1, 3)
    inten = frame.intensity if organized else frame.intensity.reshape(1, -1)
    write_pcd(tmp_path / "cv" / "pit" / "20260101T000000Z" / "f.pcd", xyz, inten)
    write_pcd(tmp_path / "other" / "pit" / "20260101T000000Z" / "f.pcd", xyz @ turn.T, inten)
    config = resolve({})
    cv, _ = run_pipeline(_scene(tmp_path / "cv"), config)
    other, _ = run_pipeline(_scene(tmp_path / "other"), config)
    found = lambda s: sorted(tuple(sorted(p.tolist())) for p in s["point_indices"].values)  # noqa: E731
    assert len(found(cv)) >= 3
    assert found(other) == found(cv)
    assert np.allclose(other["length_m"].values, cv["length_m"].values, rtol=1e-3)
