"""TOF capture source: PCD (ascii, binary, binary_compressed) and PLY, organized indices."""

import json

import numpy as np
import open3d as o3d
import pytest

from rockcat.errors import InputError
from rockcat.plugins.sources import tof
from rockcat.scan import list_files
from rockcat.synth.tof_archive import write_pcd


@pytest.fixture(scope="module")
def frame():
    from rockcat.synth.tof import render_frame

    return render_frame(4)


def _scene(root):
    out = list(tof.scan(root, list_files(root)))
    assert len(out) == 1 and not hasattr(out[0], "problem"), out
    return out[0]


@pytest.mark.parametrize("fmt", ["ascii", "binary", "binary_compressed", "ply"])
def test_every_format_loads_the_same_points(tmp_path, frame, fmt):
    cap = tmp_path / "site" / "20260301T000000Z"
    if fmt in ("ascii", "binary"):
        write_pcd(cap / "frame_0000.pcd", frame.xyz, frame.intensity, fmt)
    else:
        cap.mkdir(parents=True)
        pc = o3d.t.geometry.PointCloud(o3d.core.Tensor(frame.xyz.reshape(-1, 3)))
        pc.point.intensity = o3d.core.Tensor(frame.intensity.reshape(-1, 1))
        name = "frame_0000.pcd" if fmt == "binary_compressed" else "frame_0000.ply"
        o3d.t.io.write_point_cloud(str(cap / name), pc, compressed=fmt == "binary_compressed")
    ds = tof.load(_scene(tmp_path))
    valid = np.isfinite(frame.xyz.reshape(-1, 3)).all(axis=1)
    assert ds.sizes["point"] == valid.sum()
    np.testing.assert_allclose(ds["xyz"].values, frame.xyz.reshape(-1, 3)[valid], atol=1e-4)
    assert np.array_equal(ds["raw_index"].values, np.flatnonzero(valid))
    if fmt in ("ascii", "binary"):  # written organized
        assert (ds.attrs["width"], ds.attrs["height"]) == (176, 144)
    else:  # Open3D writes these unorganized; the header says so and is followed
        assert (ds.attrs["width"], ds.attrs["height"]) == (176 * 144, 1)


def test_capture_json_gives_pose_and_site(tmp_path, frame):
    cap = tmp_path / "bench-9" / "20260301T120000Z"
    write_pcd(cap / "frame_0000.pcd", frame.xyz, frame.intensity)
    (cap / "capture.json").write_text(json.dumps({"model": "SR4030", "site": "bench-9",
                                                  "sensor_to_world": frame.sensor_to_world.tolist(),
                                                  "world_up": [0, 0, -1]}))
    s = _scene(tmp_path)
    assert s.meta["mission"] == "bench-9" and s.meta["instrument"] == "SR4030"
    assert s.meta["acquired_at"].startswith("2026-03-01T12:00")
    up = np.asarray(json.loads(tof.load(s).attrs["up"]))
    assert up[1] < -0.7  # the sensor looks down a little: up is mostly -y


@pytest.mark.parametrize("header,problem", [
    ("VERSION 0.7\nFIELDS x y intensity\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n0 0 1\n",
     "no x y z fields"),
    ("VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 0\nHEIGHT 1\nPOINTS 0\nDATA ascii\n",
     "no points"),
    ("garbage \x01\x02 header\n", "unknown line"),
    ("VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 100\nHEIGHT 100\nPOINTS 10000\nDATA binary\n",
     "truncated"),
])
def test_broken_pcd_is_refused_with_the_cause(tmp_path, header, problem):
    f = tmp_path / "bad.pcd"
    f.write_bytes(header.encode("latin-1"))
    with pytest.raises(InputError, match=problem) as e:
        tof.read_pcd_header(f)
    assert "bad.pcd" in str(e.value)
