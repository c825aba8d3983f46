"""``rockcat eval`` on a hand-made catalogue and truth: known true and false positives."""

import json

import numpy as np

from catalog_rows import rocks_table, scene_row
from rockcat.catalog.store import Catalog
from rockcat.evaluate import BORDER, SEEN, TALL, evaluate


def _square(r0, c0, n):
    return [r0, r0, r0 + n - 1, r0 + n - 1], [c0, c0 + n - 1, c0 + n - 1, c0]


def test_eval_counts_matches_misses_and_false_positives(tmp_path):
    inst = np.zeros((100, 100), np.int32)
    inst[10:30, 10:30] = 1  # found
    inst[50:70, 50:70] = 2  # missed, 4 cm tall
    inst[80:84, 80:84] = 3  # 5 cm wide: outside the domain
    inst[90:96, 10:16] = 4  # 15 cm wide but seen by 36 px (hidden, or far): missed
    inst[0:10, 40:50] = 5  # cut by the image's top border: missed
    rocks = [
        {"id": 1, "width_m": 0.20, "height_m": 0.10, "range_m": 4.0, "touching": True},
        {"id": 2, "width_m": 0.20, "height_m": 0.04, "range_m": 12.0, "touching": False},
        {"id": 3, "width_m": 0.05, "height_m": 0.03, "range_m": 4.0, "touching": False},
        {"id": 4, "width_m": 0.15, "height_m": 0.08, "range_m": 18.0, "touching": False},
        {"id": 5, "width_m": 0.30, "height_m": 0.15, "range_m": 8.0, "touching": False},
    ]
    truth = tmp_path / "truth" / "rover"
    truth.mkdir(parents=True)
    np.savez_compressed(truth / "S_mask.npz", instance=inst)
    (truth / "S.json").write_text(json.dumps({"scene_id": "S", "mask": "S_mask.npz", "steep": False, "rocks": rocks}))

    dets = [(_square(10, 10, 20), 0.22, 0.09, 4.0),   # rock 1: width 10 % over, height 10 % under
            (_square(10, 60, 20), 0.30, 0.15, 6.0)]   # nothing there: a false positive
    rows = [{"boundary_rows": br, "boundary_cols": bc, "width_m": w, "height_m": h, "range_m": r}
            for (br, bc), w, h, r in dets]
    cat = Catalog(tmp_path / "cat")
    with cat.writer("r1") as wr:
        wr.commit(scene_row("S", image_only=False), rocks_table("S", "r1", rows), {"source_kind": "rover", "mission": "MER2"})

    rep = evaluate(cat.path, tmp_path / "truth")["rover"]
    a = rep["with_xyz/all"]
    assert (a["tp"], a["fp"], a["fn"]) == (1, 1, 3)
    assert abs(a["median_width_rel_err"] - 0.1) < 1e-9 and abs(a["median_height_rel_err"] - 0.1) < 1e-9
    tall = rep[f"with_xyz/{TALL}"]
    assert (tall["tp"], tall["fp"], tall["fn"]) == (1, 1, 2)  # the 4 cm rock is not counted there
    seen = rep[f"with_xyz/{SEEN}"]
    assert (seen["tp"], seen["fp"], seen["fn"]) == (1, 1, 2)  # nor the rock seen by 36 px
    assert rep["with_xyz/touching rocks"]["tp"] == 1
    assert rep["with_xyz/range 10-20 m"]["fn"] == 2
    cut = rep[f"with_xyz/{BORDER}"]
    assert (cut["tp"], cut["fp"], cut["fn"]) == (0, 0, 1)  # only rock 5 touches the border
