"""PLY frames are checked before Open3D reads their body (issue #30 item 4)."""

from pathlib import Path

import numpy as np
import pytest

from rockcat.errors import InputError
from rockcat.plugins.sources.ply_header import read_ply_header
from rockcat.plugins.sources.tof import MAX_POINTS, _read_points

HEAD = "ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\nend_header\n"


def _ply(path: Path, n_claimed: int, n_written: int) -> Path:
    path.write_bytes(HEAD.format(n=n_claimed).encode() + np.ones((n_written, 3), "<f4").tobytes())
    return path


def test_a_good_binary_ply_reads(tmp_path):
    f = _ply(tmp_path / "f.ply", 100, 100)
    assert read_ply_header(f, MAX_POINTS)["vertices"] == 100
    xyz, inten, w, h = _read_points(f)
    assert xyz.shape == (100, 3) and (w, h) == (100, 1)


def test_a_lying_vertex_count_is_refused_before_reading(tmp_path):
    f = _ply(tmp_path / "f.ply", 10**10, 10)
    with pytest.raises(InputError, match=r"claims 10000000000 items") as e:
        _read_points(f)
    assert str(f) in str(e.value)


def test_a_truncated_body_is_refused(tmp_path):
    f = _ply(tmp_path / "f.ply", 1000, 999)
    with pytest.raises(InputError, match="PLY is truncated"):
        _read_points(f)


@pytest.mark.parametrize("head, problem", [
    (b"plx\n", "not a PLY file"),
    (b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n", "no end_header"),
    (b"ply\nformat weird 1.0\nelement vertex 3\nproperty float x\nend_header\n", "format line"),
    (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float128 x\nend_header\n", "unknown type"),
    (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nend_header\n", "no x y z"),
    (b"ply\nformat ascii 1.0\nelement vertex many\nend_header\n", "no integer count"),
    (b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nend_header\n", "no vertices"),
])
def test_bad_headers_name_the_problem(tmp_path, head, problem):
    f = tmp_path / "f.ply"
    f.write_bytes(head)
    with pytest.raises(InputError, match=problem):
        read_ply_header(f, MAX_POINTS)
