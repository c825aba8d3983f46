"""`rockcat show` for a TOF scene: a PNG of the cloud with its boulders coloured, drawn
with the scene's up vertical — the same picture whichever axes the frame is written in."""

import numpy as np
import pytest
from matplotlib.image import imread

from rockcat.catalog.rows import rocks_table
from rockcat.catalog.show_tof import show_tof, view_basis
from rockcat.config import resolve
from rockcat.plugins.sources import tof
from rockcat.process import run_pipeline
from rockcat.scan import list_files
from rockcat.synth.tof import render_frame
from rockcat.synth.tof_archive import write_pcd
from tests.test_tof_ros_axes import OPTICAL_TO_BODY


def _picture(root, xyz, intensity, out):
    write_pcd(root / "pit" / "20260101T000000Z" / "f.pcd", xyz, intensity)
    (scene,) = tof.scan(root, list_files(root))
    state, _ = run_pipeline(scene, resolve({}))
    rocks = rocks_table(state, scene, "h", "r").to_pandas()
    return rocks, imread(show_tof(scene, rocks, out))


def test_view_basis_is_right_forward_up():
    xyz = np.array([[0.1, 0.5, 3.0], [-0.2, 0.8, 3.5], [0.0, 0.2, 2.5]])
    np.testing.assert_allclose(view_basis(xyz), [[1, 0, 0], [0, 0, 1], [0, -1, 0]], atol=1e-12)
    b = view_basis(xyz @ OPTICAL_TO_BODY.T)
    np.testing.assert_allclose(b, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)


@pytest.mark.slow
def test_the_picture_shows_the_boulders_in_any_axes(tmp_path):
    frame = render_frame(4)
    rocks, png = _picture(tmp_path / "cv", frame.xyz, frame.intensity, tmp_path / "cv.png")
    assert len(rocks) >= 3
    rgb = png[..., :3]
    coloured = np.ptp(rgb, axis=2) > 0.25  # tab10 boulder colours; the pile is grey
    grey = (np.ptp(rgb, axis=2) < 0.02) & (rgb.mean(axis=2) > 0.5) & (rgb.mean(axis=2) < 0.7)
    assert coloured.sum() > 200 and grey.sum() > 2000
    rocks_ros, png_ros = _picture(tmp_path / "ros", frame.xyz @ OPTICAL_TO_BODY.T, frame.intensity,
                                  tmp_path / "ros.png")
    assert len(rocks_ros) == len(rocks)
    differ = (np.abs(png_ros[..., :3] - rgb) > 0.1).any(axis=2)
    assert differ.mean() < 0.01  # the same picture, but for a few pixels of rounding
