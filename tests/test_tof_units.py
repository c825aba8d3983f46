"""TOF frame units: millimetres are recognised without a capture.json; units other than
metres and millimetres are refused naming the file."""

import json

import numpy as np
import pytest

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


def test_other_units_are_refused(tmp_path):
    frame = render_frame(2)
    cap = tmp_path / "site" / "20260101T000000Z"
    write_pcd(cap / "f.pcd", frame.xyz * 100, frame.intensity)
    (cap / "capture.json").write_text(json.dumps({"units": "cm"}))
    with pytest.raises(InputError, match="units 'cm'") as err:
        _load(tmp_path)
    assert "capture.json" in str(err.value)
