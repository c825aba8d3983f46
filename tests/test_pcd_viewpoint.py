"""A PCD whose points are in another frame, with the sensor pose in its VIEWPOINT, gives
the same boulders as the frame written in the sensor's own coordinates."""

import numpy as np
import pytest

from rockcat.camera import quaternion_matrix
from rockcat.config import resolve
from rockcat.errors import InputError
from rockcat.plugins.sources import tof
from rockcat.process import run_pipeline
from rockcat.scan import list_files
from rockcat.synth.tof import render_frame
from rockcat.synth.tof_archive import write_pcd


def _scene(root):
    return next(iter(tof.scan(root, list_files(root))))


@pytest.mark.slow
def test_viewpoint_pose_is_undone(tmp_path):
    frame = render_frame(3)
    q = np.array([0.9, 0.1, -0.3, 0.2])
    q /= np.linalg.norm(q)
    t = np.array([12.0, -4.0, 2.5])
    world = frame.xyz.reshape(-1, 3).astype(np.float64) @ quaternion_matrix(tuple(q)).T + t
    write_pcd(tmp_path / "a" / "site" / "20260101T000000Z" / "f.pcd", frame.xyz, frame.intensity)
    write_pcd(tmp_path / "b" / "site" / "20260101T000000Z" / "f.pcd", world.reshape(frame.xyz.shape).astype(np.float32),
              frame.intensity, viewpoint=(*t, *q))
    cfg = resolve({})
    a, _ = run_pipeline(_scene(tmp_path / "a"), cfg)
    b, _ = run_pipeline(_scene(tmp_path / "b"), cfg)
    assert np.allclose(a["xyz"].values, b["xyz"].values, atol=1e-3)
    assert a.sizes["rock"] >= 1 and a.sizes["rock"] == b.sizes["rock"]
    for pa, pb in zip(a["point_indices"].values, b["point_indices"].values):
        inter = len(set(pa) & set(pb))
        assert inter / len(set(pa) | set(pb)) > 0.95


@pytest.mark.slow
def test_a_bad_viewpoint_names_the_file(tmp_path):
    frame = render_frame(3)
    path = tmp_path / "site" / "20260101T000000Z" / "f.pcd"
    write_pcd(path, frame.xyz, frame.intensity, viewpoint=(0, 0, 0, 0, 0, 0, 0))
    with pytest.raises(InputError, match="VIEWPOINT needs tx ty tz qw qx qy qz") as err:
        tof.load(_scene(tmp_path))
    assert "f.pcd" in str(err.value)
