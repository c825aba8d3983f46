"""``rockcat eval`` on a hand-made TOF catalogue and truth: known true and false positives,
mounds, and detections too small to claim an oversize boulder."""

import json

from catalog_rows import rocks_table, scene_row
from rockcat.catalog.store import Catalog
from rockcat.evaluate import evaluate, format_report
from rockcat.evaluate_tof import ANY_SIZE, CLEAR, NO_MOUNDS


def _boulder(i, points, dims, mound=False, exposed=0.8, flush=False, range_m=3.0):
    return {"id": i, "point_indices": points, "dims_m": dims, "exposed_fraction": exposed, "mound": mound,
            "flush": flush, "visible_points": len(points), "pixels_alone": len(points), "range_m": range_m}


def test_tof_eval_counts_boulders_mounds_and_undersize_detections(tmp_path):
    boulders = [
        _boulder(1, list(range(0, 100)), [0.6, 0.5, 0.3]),               # found, dims 10 % over
        _boulder(2, list(range(100, 200)), [0.5, 0.4, 0.3], flush=True, range_m=8.0),  # missed, flush, far
        _boulder(3, list(range(200, 300)), [0.7, 0.6, 0.4], mound=True),  # a mound, reported
        _boulder(4, list(range(300, 340)), [0.3, 0.2, 0.1]),              # undersize: outside the domain
    ]
    truth = tmp_path / "truth" / "tof"
    truth.mkdir(parents=True)
    (truth / "F.json").write_text(json.dumps({"scene_id": "F", "boulders": boulders}))
    dets = [(list(range(0, 95)), (0.66, 0.55, 0.33)),      # boulder 1 (IoU 0.95)
            (list(range(200, 300)), (0.7, 0.6, 0.4)),      # the mound: a false positive
            (list(range(400, 460)), (0.45, 0.3, 0.2)),     # pile, measured 0.45 m: a false positive
            (list(range(500, 530)), (0.30, 0.2, 0.1)),     # pile, measured 0.30 m: no oversize claim
            (list(range(300, 340)), (0.3, 0.2, 0.1))]      # the undersize boulder: neither
    rows = [{"point_indices": pts, "length_m": a, "width_m": b, "height_m": c} for pts, (a, b, c) in dets]
    cat = Catalog(tmp_path / "cat")
    with cat.writer("r1") as wr:
        wr.commit(scene_row("F", source_kind="tof", image_only=False), rocks_table("F", "r1", rows),
                  {"source_kind": "tof", "mission": "TOF"})

    full = evaluate(cat.path, tmp_path / "truth")
    assert "tof: dirt mounds reported as boulders: 1 of 1" in format_report(full)
    rep = full["tof"]
    a = rep["all"]
    assert (a["tp"], a["fp"], a["fn"]) == (1, 2, 1)
    assert abs(a["median_dim_rel_err"] - 0.1) < 1e-9
    anysize = rep[ANY_SIZE]
    assert (anysize["tp"], anysize["fp"], anysize["fn"]) == (1, 3, 1)
    assert rep["nearly flush"]["fn"] == 1 and rep["nearly flush"]["tp"] == 0
    assert (rep["far (> 4 m)"]["tp"], rep["far (> 4 m)"]["fn"]) == (0, 1)
    assert (rep["beyond 7.5 m"]["tp"], rep["beyond 7.5 m"]["fn"], rep["beyond 7.5 m"]["precision"]) == (0, 1, None)
    assert rep["mounds"] == {"total": 1, "reported": 1}
    no_mounds = rep[NO_MOUNDS]  # the pile detection still counts, the mound does not
    assert (no_mounds["tp"], no_mounds["fp"], no_mounds["fn"]) == (1, 1, 1)
    clear = rep[CLEAR]  # boulder 1 only: boulder 2 is flush and far
    assert (clear["tp"], clear["fn"]) == (1, 0)
    assert clear["precision"] is None and clear["fp"] is None  # a subset of the truth: recall only


def test_tof_eval_splits_dimension_errors_by_what_the_catalogue_says_of_them(tmp_path):
    """Errors of the dimensions across the line of sight (outline in view or cut) and of
    the completed depth are reported apart, and the occlusion flag is counted against the
    truth's partly hidden boulders (showing under 90 % of what they would show alone)."""
    clear = _boulder(1, list(range(0, 100)), [0.6, 0.5, 0.4])
    hidden = {**_boulder(2, list(range(100, 200)), [0.8, 0.5, 0.4]), "pixels_alone": 200}  # half hidden
    truth = tmp_path / "truth" / "tof"
    truth.mkdir(parents=True)
    (truth / "F.json").write_text(json.dumps({"scene_id": "F", "boulders": [clear, hidden]}))
    rows = [  # boulder 1 seen whole: across 10 % over, its depth (the height) 50 % short
            {"point_indices": list(range(0, 100)), "length_m": 0.66, "width_m": 0.55, "height_m": 0.2,
             "depth_dimension": "height_m", "occluded": False, "at_image_border": False},
            # boulder 2 behind another: its silhouette 25 % and 20 % short (lower bounds)
            {"point_indices": list(range(100, 200)), "length_m": 0.6, "width_m": 0.4, "height_m": 0.4,
             "depth_dimension": "height_m", "occluded": True, "at_image_border": False}]
    cat = Catalog(tmp_path / "cat")
    with cat.writer("r1") as wr:
        wr.commit(scene_row("F", source_kind="tof", image_only=False), rocks_table("F", "r1", rows),
                  {"source_kind": "tof", "mission": "TOF"})
    full = evaluate(cat.path, tmp_path / "truth")
    dims = full["tof"]["dimensions"]
    in_view, cut, depth = dims["across, outline in view"], dims["across, outline cut"], dims["depth"]
    assert in_view["n"] == 2 and abs(in_view["median_signed_rel_err"] - 0.1) < 1e-9
    assert cut["n"] == 2 and abs(cut["median_signed_rel_err"] - (-0.225)) < 1e-9
    assert depth["n"] == 2 and abs(depth["median_signed_rel_err"] - (-0.25)) < 1e-9  # -0.5 and 0.0
    assert full["tof"]["occlusion"] == {"hidden_flagged": 1, "hidden": 1, "clear_flagged": 0, "clear": 1}
    assert "tof: flagged occluded: 1 of 1 partly hidden boulders, 0 of 1 others" in format_report(full)
