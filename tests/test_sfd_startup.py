"""A plain `rockcat sfd` (no overlap counting) reads, fits, writes its CSV and plot
without importing numba or xarray — each half a second or more of start-up, most of the
command's time on a compacted catalogue — and its CSV holds the values of
`SFD.table()`. (pandas is imported: the read-only query path hands DuckDB the Parquet
parts as pyarrow datasets, and ``pyarrow._dataset`` imports pandas, about 0.4 s; issue
#30 put a connection that cannot write before that start-up cost.)"""

import subprocess
import sys

import numpy as np
import pandas as pd

from catalog_rows import rocks_table, scene_row
from rockcat.catalog.sfd import from_catalog
from rockcat.catalog.store import Catalog

SITE = {"mission": "MER2", "site": 7, "site_frame": "SITE_FRAME"}


def _catalog(tmp_path):
    cat = Catalog(tmp_path / "cat")
    rocks = [{"diameter_m": d, "width_m": d, "range_m": r, "site_x_m": 1.0, "site_y_m": 2.0}
             for d, r in ((0.3, 3.0), (0.2, 8.0), (0.5, 4.0), (0.15, 12.0), (0.25, 6.0), (0.4, 2.0))]
    bands = [2.0] * 10 + [3.0] * 10
    with cat.writer("r1") as w:
        w.commit(scene_row("A", imaged_area_m2=50.0, sol=10, area_by_range_m2=bands, **SITE),
                 rocks_table("A", "r1", rocks, sol=10, **SITE), {"source_kind": "rover", "mission": "MER2"})
    return cat.path


def test_a_plain_sfd_imports_neither_numba_nor_xarray(tmp_path):
    cat = _catalog(tmp_path)
    out = tmp_path / "sfd"
    code = (
        "import sys\n"
        "from rockcat.cli import main\n"
        f"for extra in ([], ['--max-range', '10']):\n"
        f"    assert main(['sfd', '--no-dedupe', '--catalog', {str(cat)!r}, '--out', {str(out)!r}] + extra) == 0\n"
        "print(sorted(m for m in ('numba', 'xarray') if m in sys.modules))\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "6 rocks over 50.0 m^2" in run.stdout and "5 rocks over 20.0 m^2" in run.stdout  # under 10 m: 5 rocks, 10 bands
    assert run.stdout.strip().splitlines()[-1] == "[]"
    assert out.with_suffix(".png").stat().st_size > 0


def test_the_csv_holds_the_table(tmp_path):
    sfd = from_catalog(_catalog(tmp_path), dedupe=False)
    csv = pd.read_csv(sfd.write_csv(tmp_path / "sfd.csv"))
    table = sfd.table()
    assert list(csv.columns) == list(table.columns)
    np.testing.assert_array_equal(csv.to_numpy(), table.to_numpy())  # %.17g: every digit
