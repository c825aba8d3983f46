"""A TOF frame in the OpenGL camera axes (looking along -z, y up) and without a
capture.json: the source turns its up toward +y, says so in the notes, and the pipeline finds
the boulders it finds in the same frame in the optical axes (z forward, y down)."""

import json

import numpy as np
import pytest

from rockcat.config import resolve
from rockcat.plugins.sources import tof
from rockcat.process import run_pipeline
from rockcat.scan import list_files
from rockcat.synth.tof import render_frame
from rockcat.synth.tof_archive import write_pcd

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
def test_a_frame_in_opengl_axes_finds_the_same_boulders(tmp_path):
    frame = render_frame(4)
    write_pcd(tmp_path / "cv" / "pit" / "20260101T000000Z" / "f.pcd", frame.xyz, frame.intensity)
    write_pcd(tmp_path / "gl" / "pit" / "20260101T000000Z" / "f.pcd", frame.xyz @ HALF_TURN_ABOUT_X, frame.intensity)
    config = resolve({})
    cv, _ = run_pipeline(_scene(tmp_path / "cv"), config)
    gl, _ = run_pipeline(_scene(tmp_path / "gl"), config)
    found = lambda s: sorted(tuple(sorted(p.tolist())) for p in s["point_indices"].values)  # noqa: E731
    assert len(found(cv)) >= 3
    assert found(gl) == found(cv)
    assert np.allclose(gl["length_m"].values, cv["length_m"].values, rtol=1e-3)
