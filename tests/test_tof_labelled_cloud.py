"""A catalogued TOF frame's labelled cloud (``clouds/<scene>.ply``): a binary PLY that
Open3D reads, whose labels are the catalogue's boulders, point for point."""

import numpy as np
import open3d as o3d
import pytest

from rockcat.catalog.query import query
from rockcat.synth.tof_archive import write_tof
from rockcat.workflows.flow import reprocess
from prefect_server import SERVER

FIELDS = [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4"), ("label", "<i4"), ("raw_index", "<i4"),
          ("red", "u1"), ("green", "u1"), ("blue", "u1")]

pytestmark = [pytest.mark.slow, *SERVER]  # processes an archive through the workflow


def _vertices(path):
    """Return the PLY's vertex records, checking its header names ``FIELDS``."""
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    assert header[1] == "format binary_little_endian 1.0"
    assert [line.split()[-1] for line in header if line.startswith("property")] == [f for f, _ in FIELDS]
    n = int(next(line for line in header if line.startswith("element vertex")).split()[-1])
    return np.frombuffer(data[end:], dtype=FIELDS, count=n)


def test_the_cloud_opens_in_open3d_and_its_labels_are_the_boulders(tmp_path):
    write_tof(tmp_path / "tof", 4)
    cat = tmp_path / "cat"
    assert reprocess(roots=[str(tmp_path / "tof" / "archive")], catalog=str(cat), workers=0)["ok"] == 1
    (ply,) = sorted((cat / "clouds").glob("*.ply"))
    v = _vertices(ply)
    cloud = o3d.io.read_point_cloud(str(ply))
    assert len(cloud.points) == len(v) > 1000
    assert np.allclose(np.asarray(cloud.points), np.column_stack([v["x"], v["y"], v["z"]]))
    assert cloud.has_colors()
    rocks = query(cat, "SELECT * FROM rocks").to_pylist()
    assert len(rocks) >= 3
    labelled = {int(k): set(v["raw_index"][v["label"] == k].tolist()) for k in np.unique(v["label"]) if k > 0}
    assert sorted(map(sorted, labelled.values())) == sorted(sorted(r["point_indices"]) for r in rocks)
    for r in rocks:  # each row's measurements, from the same points
        pts = v[np.isin(v["raw_index"], r["point_indices"])]
        centroid = np.array([pts["x"].mean(), pts["y"].mean(), pts["z"].mean()])
        assert r["source_kind"] == "tof" and r["area_px"] == len(r["point_indices"]) == len(pts)
        assert abs(r["range_m"] - np.linalg.norm(centroid)) < 1e-3
        assert r["feature_size_m"] in (0.5, 0.3, 0.2) and r["score"] > 0
        assert r["length_m"] >= r["width_m"] >= r["height_m"] > 0 and r["volume_m3"] > 0
    pile = v[v["label"] == 0]
    assert (pile["red"] == 150).all() and (pile["green"] == 150).all() and (pile["blue"] == 150).all()
