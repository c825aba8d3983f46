"""With the intensity test on, a rejected dirt mound's points are closed to the
flat-face extension: a boulder beside the mound is not grown onto it, so turning the
test on loses no boulder found without it (synthetic frame 606024, seed 606's 25th:
a 0.50 m nearly flush boulder touching a mound had grown to IoU 0.49 once the mound
was no longer a boulder of its own)."""

import pytest
import json

from rockcat.config import resolve
from rockcat.plugins.sources import tof
from rockcat.process import run_pipeline
from rockcat.scan import list_files
from rockcat.synth.tof_archive import write_tof
from tests.test_tof_pipeline import _found as found_by_iou


def _found(state, truth) -> set[int]:
    """The ids of the truth boulders a detection matches (IoU >= 0.5)."""
    return {i for i, hit in found_by_iou(state, truth).items() if hit}


@pytest.mark.slow
def test_a_boulder_beside_a_rejected_mound_keeps_its_footprint(tmp_path):
    write_tof(tmp_path, 606024)
    (scene,) = tof.scan(tmp_path / "archive", list_files(tmp_path / "archive"))
    (truth,) = [json.loads(p.read_text()) for p in (tmp_path / "truth" / "tof").glob("*.json")]
    off, _ = run_pipeline(scene, resolve({}))
    on, _ = run_pipeline(scene, resolve({"tof": {"classify": {"intensity_test": True}}}))
    mounds = {b["id"] for b in truth["boulders"] if b["mound"]}
    f_off, f_on = _found(off, truth), _found(on, truth)
    assert mounds & f_off and not mounds & f_on  # the mound passes as a boulder without the test only
    assert f_off - mounds <= f_on, (f_off, f_on)  # and no boulder is lost with it
