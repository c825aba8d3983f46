"""A frame's intensity is found under the names other tools give it, or the one
capture.json names (a named field that is absent is refused with the frame's fields
listed); a frame with none loads without intensity and says so."""

import json

import numpy as np
import open3d as o3d
import pytest

from rockcat.errors import InputError
from rockcat.plugins.sources import tof
from rockcat.scan import list_files

N = 64


def _points(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    xyz = rng.uniform(-1, 1, (N, 3)).astype(np.float32)
    xyz[:, 2] += 3.0  # in front of the sensor, in metres
    return xyz, rng.uniform(600, 4000, N).astype(np.float32)


def _scene(root):
    out = list(tof.scan(root, list_files(root)))
    assert len(out) == 1, out
    return out[0]


def _write(path, xyz, fields: dict[str, np.ndarray]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    pc = o3d.t.geometry.PointCloud(o3d.core.Tensor(xyz))
    for name, v in fields.items():
        pc.point[name] = o3d.core.Tensor(v.reshape(-1, 1))
    assert o3d.t.io.write_point_cloud(str(path), pc)


@pytest.mark.parametrize("name,suffix", [("scalar_Intensity", "ply"), ("amplitude", "pcd"),
                                         ("Reflectivity", "ply"), ("intensity", "pcd")])
def test_intensity_under_another_name_is_read(tmp_path, name, suffix):
    xyz, inten = _points()
    _write(tmp_path / "site" / "20260301T000000Z" / f"frame.{suffix}", xyz, {name: inten})
    scene = _scene(tmp_path)
    assert not hasattr(scene, "problem"), scene
    ds = tof.load(scene)
    np.testing.assert_allclose(ds["intensity"].values, inten)


def test_intensity_is_preferred_over_other_candidates(tmp_path):
    xyz, inten = _points()
    _write(tmp_path / "s" / "c" / "frame.ply", xyz, {"amplitude": inten * 0 + 1, "intensity": inten})
    np.testing.assert_allclose(tof.load(_scene(tmp_path))["intensity"].values, inten)


def test_capture_json_names_the_field(tmp_path):
    xyz, inten = _points()
    cap = tmp_path / "s" / "20260301T000000Z"
    _write(cap / "frame.pcd", xyz, {"intensity": inten * 0 + 1, "confidence": inten})
    (cap / "capture.json").write_text(json.dumps({"intensity_field": "confidence"}))
    np.testing.assert_allclose(tof.load(_scene(tmp_path))["intensity"].values, inten)


@pytest.mark.parametrize("suffix", ["ply", "pcd"])
def test_a_named_field_that_is_absent_is_refused_naming_file_and_fields(tmp_path, suffix):
    xyz, inten = _points()
    cap = tmp_path / "s" / "20260301T000000Z"
    _write(cap / f"frame.{suffix}", xyz, {"intensity": inten})
    (cap / "capture.json").write_text(json.dumps({"intensity_field": "signal_strength"}))
    out = list(tof.scan(tmp_path, list_files(tmp_path)))
    if suffix == "pcd":  # the header is checked at scan time
        assert "signal_strength" in out[0].problem and out[0].path.endswith("frame.pcd")
        return
    with pytest.raises(InputError, match="no field 'signal_strength'.*fields: .*intensity") as e:
        tof.load(out[0])
    assert "frame.ply" in str(e.value)


@pytest.mark.parametrize("suffix", ["ply", "pcd"])
def test_a_frame_without_any_intensity_loads_without_it_and_says_so(tmp_path, suffix):
    xyz, inten = _points()
    _write(tmp_path / "s" / "c" / f"frame.{suffix}", xyz, {"range_mm": inten})
    state = tof.load(_scene(tmp_path))
    assert state.attrs["intensity_missing"] and np.isnan(state["intensity"].values).all()
    assert state.sizes["point"] == len(xyz)
    (note,) = [n for n in state.attrs["notes"] if n.startswith("intensity:")]
    assert "no intensity field" in note and "without the intensity filter" in note and "intensity_field" in note
