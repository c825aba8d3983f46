"""TOF frame units and capture.json shapes: millimetres are recognised without a
capture.json; metres, centimetres and millimetres are read from it in the shapes tools
write; what rockcat cannot read there is noted and ignored."""

import json

import numpy as np

from rockcat.errors import InputError
from rockcat.plugins.sources import tof
from rockcat.scan import list_files
from rockcat.synth.tof import render_frame
from rockcat.synth.tof_archive import write_pcd


def _load(root):
    scenes = list(tof.scan(root, list_files(root)))
    if scenes and isinstance(scenes[0], tof.ScanProblem):
        raise InputError(scenes[0].path, scenes[0].problem)
    return tof.load(scenes[0])


def test_a_millimetre_frame_without_capture_json_is_read_in_metres(tmp_path):
    frame = render_frame(2)
    write_pcd(tmp_path / "m" / "site" / "20260101T000000Z" / "f.pcd", frame.xyz, frame.intensity)
    write_pcd(tmp_path / "mm" / "site" / "20260101T000000Z" / "f.pcd", frame.xyz * 1000, frame.intensity)
    m, mm = _load(tmp_path / "m"), _load(tmp_path / "mm")
    assert (m.attrs["units"], mm.attrs["units"]) == ("m", "mm")
    assert np.allclose(m["xyz"].values, mm["xyz"].values, atol=1e-5)


def test_centimetres_are_read_and_unknown_units_noted(tmp_path):
    """capture.json in centimetres is read as such; a units word rockcat does not know is
    ignored with a note, and the units are inferred from the ranges (issue #30 item 6)."""
    frame = render_frame(2)
    ref = tmp_path / "ref" / "site" / "20260101T000000Z"
    write_pcd(ref / "f.pcd", frame.xyz, frame.intensity)
    cap = tmp_path / "cm" / "site" / "20260101T000000Z"
    write_pcd(cap / "f.pcd", frame.xyz * 100, frame.intensity)
    (cap / "capture.json").write_text(json.dumps({"units": {"xyz": "cm", "intensity": "DN"}}))
    odd = tmp_path / "odd" / "site" / "20260101T000000Z"
    write_pcd(odd / "f.pcd", frame.xyz, frame.intensity)
    (odd / "capture.json").write_text(json.dumps({"units": "furlong", "vendor_blob": {"a": 1}}))
    m, cm, o = _load(tmp_path / "ref"), _load(tmp_path / "cm"), _load(tmp_path / "odd")
    assert np.allclose(m["xyz"].values, cm["xyz"].values, atol=1e-5)
    assert np.allclose(m["xyz"].values, o["xyz"].values)
    assert any('units "furlong" not read' in n for n in o.attrs["notes"])
    assert any("keys not read: vendor_blob" in n for n in o.attrs["notes"])


def test_pose_under_either_key_and_as_16_numbers(tmp_path):
    frame = render_frame(2)
    pose = np.eye(4)
    pose[:3, 3] = (1.0, 2.0, 3.0)
    outs = []
    for name, doc in (("a", {"sensor_to_world": pose.tolist()}), ("b", {"world_from_sensor": pose.ravel().tolist()})):
        cap = tmp_path / name / "site" / "20260101T000000Z"
        write_pcd(cap / "f.pcd", frame.xyz, frame.intensity)
        (cap / "capture.json").write_text(json.dumps(doc))
        outs.append(_load(tmp_path / name))
    assert outs[0].attrs["to_site"] == outs[1].attrs["to_site"] and outs[0].attrs["site_frame"] == "WORLD_FRAME"


def test_unparsable_capture_json_fails_each_frame_by_name(tmp_path):
    frame = render_frame(2)
    cap = tmp_path / "site" / "20260101T000000Z"
    for i in range(2):
        write_pcd(cap / f"frame_{i}.pcd", frame.xyz, frame.intensity)
    (cap / "capture.json").write_text('{"units": ')
    out = list(tof.scan(tmp_path, list_files(tmp_path)))
    assert len(out) == 2 and all(isinstance(p, tof.ScanProblem) for p in out)
    assert sorted(p.path.rsplit("/", 1)[1] for p in out) == ["frame_0.pcd", "frame_1.pcd"]
    assert all("capture.json is not valid JSON" in p.problem for p in out)
