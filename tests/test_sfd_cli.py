"""`rockcat sfd` on a hand-made catalogue of two overlapping frames of one site: it
says what it left out, `--no-dedupe` gives the plain sums, and a rock-level condition
is reported as leaving the area unfiltered."""

import numpy as np
import pandas as pd

from catalog_rows import rocks_table, scene_row
from rockcat.catalog.coverage import cell_keys, cell_runs
from rockcat.catalog.store import Catalog
from rockcat.cli import main

SITE = {"mission": "MER2", "site": 7, "site_frame": "SITE_FRAME"}


def _frame(x0: float) -> dict:
    """Coverage of a 10 x 5 m frame starting at x0 (0.25 m cells: 800 cells)."""
    gx, gy = np.meshgrid(np.arange(x0, x0 + 10, 0.25) + 0.1, np.arange(0, 5, 0.25) + 0.1)
    starts, lengths = cell_runs(cell_keys(np.column_stack([gx.ravel(), gy.ravel()]), 0.25))
    return {"coverage_cell_m": 0.25, "coverage_starts": starts.tolist(), "coverage_lengths": lengths.tolist()}


def _rock(x: float, d: float, rng: float) -> dict:
    return {"site_x_m": x, "site_y_m": 2.0, "diameter_m": d, "width_m": d, "range_m": rng}


def test_sfd_reports_the_overlap_it_counted_once(tmp_path, capsys):
    cat = Catalog(tmp_path / "cat")
    part = {"source_kind": "rover", "mission": "MER2"}
    with cat.writer("r1") as w:  # frames at x 0-10 and 5-15 m: half of each is shared
        w.commit(scene_row("A", imaged_area_m2=50.0, sol=10, **SITE, **_frame(0.0)),
                 rocks_table("A", "r1", [_rock(2.0, 0.3, 3.0), _rock(7.0, 0.4, 8.0)], sol=10, **SITE), part)
        w.commit(scene_row("B", imaged_area_m2=50.0, sol=11, **SITE, **_frame(5.0)),
                 rocks_table("B", "r1", [_rock(7.05, 0.42, 2.5), _rock(12.0, 0.2, 4.0)], sol=11, **SITE), part)
    out = tmp_path / "sfd"
    assert main(["sfd", "--catalog", str(cat.path), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "3 rocks over 75.0 m^2" in text
    assert "1 repeat observations of a rock left out; area 75.0 of 100.0 m^2" in text
    table = pd.read_csv(out.with_suffix(".csv"))
    assert table["cum_number_per_m2"].max() == 3 / 75.0  # at the smallest size
    assert out.with_suffix(".png").stat().st_size > 0

    assert main(["sfd", "--catalog", str(cat.path), "--out", str(out), "--no-dedupe"]) == 0
    text = capsys.readouterr().out
    assert "4 rocks over 100.0 m^2" in text and "repeat" not in text

    assert main(["sfd", "--catalog", str(cat.path), "--out", str(out), "--where", "sol = 11"]) == 0
    assert "2 rocks over 50.0 m^2" in capsys.readouterr().out  # one frame: nothing to share
    assert main(["sfd", "--catalog", str(cat.path), "--out", str(out), "--where", "range_m < 5"]) == 0
    text = capsys.readouterr().out
    assert "3 rocks over 75.0 m^2" in text and "the area is that of every ok scene" in text
