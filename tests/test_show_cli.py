"""`rockcat show SCENE --catalog CAT --out PNG` on catalogued scenes: the rover image
with its rocks drawn, and a TOF frame's labelled cloud; an unknown scene is one line."""

import numpy as np
import pytest
from matplotlib.image import imread

from rockcat.catalog.query import query
from rockcat.cli import main
from rockcat.synth.tof_archive import write_tof
from rockcat.workflows.flow import reprocess
from prefect_server import SERVER

pytestmark = [pytest.mark.slow, *SERVER]


def _coloured(png) -> int:
    rgb = png[..., :3]
    return int((np.ptp(rgb, axis=2) > 0.25).sum())


def test_show_draws_rover_rocks_and_tof_boulders(tmp_path, small_archive, capsys):
    write_tof(tmp_path / "tof", 4)
    cat = tmp_path / "cat"
    out = reprocess(roots=[str(small_archive / "archive"), str(tmp_path / "tof" / "archive")], catalog=str(cat), workers=0)
    assert out["ok"] == 4
    rows = query(cat, "SELECT scene_id, source_kind, count(*) AS n FROM rocks GROUP BY ALL ORDER BY n DESC").to_pylist()
    for kind in ("rover", "tof"):
        sid = next(r["scene_id"] for r in rows if r["source_kind"] == kind)
        png = tmp_path / f"{kind}.png"
        assert main(["show", sid, "--catalog", str(cat), "--out", str(png)]) == 0
        assert str(png) in capsys.readouterr().out
        assert _coloured(imread(png)) > 100  # the rocks, drawn in colour over a grey image or pile
    assert main(["show", "MER2:NOSUCHSCENE", "--catalog", str(cat), "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "NOSUCHSCENE" in err and len(err.strip().splitlines()) == 1
