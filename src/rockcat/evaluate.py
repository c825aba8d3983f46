"""``rockcat eval``: detection quality of a catalogue against synthetic truth.

Matching is one-to-one by footprint IoU >= 0.5 (rover: pixel masks, the catalogue
footprint being its boundary polygon filled; TOF: sets of organized-frame point
indices). The evaluation domain (rover) is truth rocks at least ``min_width_m`` wide
within ``max_range_m``; a detection matched to a rock outside the domain counts
neither way, an unmatched detection counts as a false positive when its own metric
size and range fall in the domain (image-only detections: always). Reported per
scene kind and size bin, for steep-terrain scenes and touching rocks separately, and
for the rocks at least 0.05 m tall — the paper's own definition of a rock, its merge
dropping candidates of less height difference — and for the rocks seen by at least
50 pixels — the paper's minimum region, under which a rock cannot be a segment of its
own (every unmatched detection counts as a false positive in both) — and for the rocks
the image border cuts (a rock at the top border of a downward-looking frame shows
only its base and front face: range sees little relief; false positives are not
counted there, as for touching rocks) — with the median relative width and height
errors of matched rocks.
"""

from __future__ import annotations

import json

from pathlib import Path

import numpy as np
from skimage.draw import polygon as fill_polygon

from rockcat.errors import RockcatError
from rockcat.evaluate_tof import evaluate_tof
from rockcat.tally import Tally

SIZE_BINS = (0.10, 0.20, 0.40, 0.80, np.inf)
MIN_HEIGHT_M = 0.05  # Di et al.'s own cut: candidates with less height difference are dropped
TALL = "rocks >= 0.05 m tall"
MIN_SEEN_PX = 50  # Di et al.'s minimum region: a rock seen by fewer pixels is no mean-shift region of its own
SEEN = "rocks seen by >= 50 px"
BORDER = "rocks cut by the image border"


def _bin(w: float) -> str:
    for lo, hi in zip(SIZE_BINS[:-1], SIZE_BINS[1:]):
        if lo <= w < hi:
            return f"{lo:.2f}-{hi:.2f} m" if np.isfinite(hi) else f">= {lo:.2f} m"
    return "< 0.10 m"


def _range_bin(r: float) -> str:
    return "range 0-5 m" if r < 5 else "range 5-10 m" if r < 10 else "range 10-20 m"


def match(truth_ids: np.ndarray, det_ids: np.ndarray, n_truth: int, n_det: int, min_iou: float = 0.5):
    """Return [(truth index, det index, iou)] matched one-to-one by IoU >= ``min_iou``
    (labels start at 1; greedy by IoU, which is exact above 0.5)."""
    both = (truth_ids > 0) & (det_ids > 0)
    pair = np.bincount(truth_ids[both].astype(np.int64) * (n_det + 1) + det_ids[both], minlength=(n_truth + 1) * (n_det + 1))
    pair = pair.reshape(n_truth + 1, n_det + 1)
    ta = np.bincount(truth_ids.ravel(), minlength=n_truth + 1)
    da = np.bincount(det_ids.ravel(), minlength=n_det + 1)
    ti, di = np.nonzero(pair)
    keep = (ti > 0) & (di > 0)
    ti, di = ti[keep], di[keep]
    inter = pair[ti, di]
    iou = inter / (ta[ti] + da[di] - inter)
    order = np.argsort(-iou)
    used_t, used_d, out = set(), set(), []
    for k in order:
        if iou[k] < min_iou:
            break
        if ti[k] in used_t or di[k] in used_d:
            continue
        used_t.add(ti[k])
        used_d.add(di[k])
        out.append((int(ti[k]), int(di[k]), float(iou[k])))
    return out


def rasterise(rocks, shape) -> np.ndarray:
    lab = np.zeros(shape, np.int32)
    for k, r in enumerate(rocks.itertuples(), start=1):
        if r.boundary_rows is None or len(r.boundary_rows) < 3:
            continue
        rr, cc = fill_polygon(np.asarray(r.boundary_rows) + 0.5, np.asarray(r.boundary_cols) + 0.5, shape)
        lab[rr, cc] = k
    return lab


def evaluate(catalog: str | Path, truth: str | Path, min_width_m: float = 0.10, max_range_m: float = 20.0) -> dict:
    """Return the evaluation report (see the module docstring) as a dict."""
    from rockcat.catalog.query import query

    truth = Path(truth)
    files = sorted((truth / "rover").glob("*.json")) if (truth / "rover").is_dir() else []
    tof_files = sorted((truth / "tof").glob("*.json")) if (truth / "tof").is_dir() else []
    if not files and not tof_files:
        raise RockcatError(f"{truth}: no truth files (expected rover/*.json or tof/*.json)")
    cat = query(catalog, "SELECT * FROM rocks").to_pandas()
    scenes = query(catalog, "SELECT scene_id, status, image_only FROM scenes").to_pandas()
    by_scene = {sid: g for sid, g in cat.groupby("scene_id")} if len(cat) else {}
    report: dict = {"rover": {}, "tof": {}, "scenes": []}
    tallies: dict[str, Tally] = {}

    def tally(key: str) -> Tally:
        return tallies.setdefault(key, Tally())

    for f in files:
        t = json.loads(f.read_text())
        sid = t["scene_id"]
        srow = scenes[scenes.scene_id == sid]
        if srow.empty:
            continue
        image_only = bool(srow.image_only.iloc[0])
        mode = "image_only" if image_only else "with_xyz"
        inst = np.load(f.parent / t["mask"])["instance"].astype(np.int32)
        rocks_t = {r["id"]: r for r in t["rocks"]}
        n_t = int(inst.max())
        dets = by_scene.get(sid)
        dets = dets.reset_index(drop=True) if dets is not None else cat.iloc[:0]
        det_lab = rasterise(dets, inst.shape)
        pairs = match(inst, det_lab, n_t, len(dets))
        matched_t = {p[0]: p[1] for p in pairs}
        matched_d = {p[1]: p[0] for p in pairs}
        in_domain = {i: r["width_m"] >= min_width_m and r["range_m"] <= max_range_m for i, r in rocks_t.items()}
        seen_px = np.bincount(inst.ravel(), minlength=n_t + 1)
        on_border = set(np.unique(np.concatenate([inst[0], inst[-1], inst[:, 0], inst[:, -1]])).tolist())
        scene_t = Tally()
        for i, r in rocks_t.items():
            if not in_domain[i]:
                continue
            keys = [f"{mode}/all", f"{mode}/{_bin(r['width_m'])}", f"{mode}/{_range_bin(r['range_m'])}"]
            if t.get("steep"):
                keys.append(f"{mode}/steep terrain")
            if r.get("touching"):
                keys.append(f"{mode}/touching rocks")
            if r["height_m"] >= MIN_HEIGHT_M:
                keys.append(f"{mode}/{TALL}")
            if seen_px[i] >= MIN_SEEN_PX:
                keys.append(f"{mode}/{SEEN}")
            if i in on_border:
                keys.append(f"{mode}/{BORDER}")
            one = Tally()
            if i in matched_t:
                one.tp = 1
                d = dets.iloc[matched_t[i] - 1]
                if d.width_m is not None and np.isfinite(d.width_m):
                    one.width_err.append(abs(d.width_m - r["width_m"]) / r["width_m"])
                if d.height_m is not None and np.isfinite(d.height_m) and r["height_m"] > 0:
                    one.height_err.append(abs(d.height_m - r["height_m"]) / r["height_m"])
            else:
                one.fn = 1
            for k in keys:
                tally(k).add(one)
            scene_t.add(one)
        for j in range(1, len(dets) + 1):
            if j in matched_d:
                continue
            d = dets.iloc[j - 1]
            metric_ok = d.width_m is not None and np.isfinite(d.width_m) and np.isfinite(d.range_m)
            if image_only or (metric_ok and d.width_m >= min_width_m and d.range_m <= max_range_m):
                fp = Tally(fp=1)
                tally(f"{mode}/all").add(fp)
                tally(f"{mode}/{TALL}").add(fp)  # merge keeps only rocks that tall
                tally(f"{mode}/{SEEN}").add(fp)
                w = d.width_m if metric_ok else None
                if w is not None:
                    tally(f"{mode}/{_bin(w)}").add(fp)
                    tally(f"{mode}/{_range_bin(d.range_m)}").add(fp)
                if t.get("steep"):
                    tally(f"{mode}/steep terrain").add(fp)
                scene_t.add(fp)
        report["scenes"].append({"scene_id": sid, "mode": mode, "steep": bool(t.get("steep")), **scene_t.report()})
    if tof_files:
        report["tof"] = evaluate_tof(tof_files, by_scene, scenes)
    report["rover"] = {k: v.report() for k, v in sorted(tallies.items())}
    report["domain"] = {"min_width_m": min_width_m, "max_range_m": max_range_m, "min_iou": 0.5}
    return report


def format_report(rep: dict) -> str:
    """Return the report as an aligned text table."""
    lines = [f"{'rover subset':40s} {'TP':>5s} {'FP':>5s} {'FN':>5s} {'prec':>6s} {'rec':>6s} {'F1':>6s} {'w err':>6s} {'h err':>6s}"]
    fmt = lambda v: f"{v:6.3f}" if isinstance(v, float) else f"{'-':>6s}"  # noqa: E731
    for k, v in rep["rover"].items():
        lines.append(f"{k:40s} {v['tp']:5d} {v['fp']:5d} {v['fn']:5d} {fmt(v['precision'])} {fmt(v['recall'])} "
                     f"{fmt(v['f1'])} {fmt(v['median_width_rel_err'])} {fmt(v['median_height_rel_err'])}")
    for k, v in (rep.get("tof") or {}).items():
        if isinstance(v, dict) and "tp" in v:
            fp = f"{v['fp']:5d}" if v["fp"] is not None else f"{'-':>5s}"
            lines.append(f"tof/{k:36s} {v['tp']:5d} {fp} {v['fn']:5d} {fmt(v['precision'])} {fmt(v['recall'])} "
                         f"{fmt(v['f1'])} {fmt(v.get('median_dim_rel_err'))} {'':>6s}")
    mounds = (rep.get("tof") or {}).get("mounds")
    if mounds and mounds["total"]:
        lines.append(f"tof: dirt mounds reported as boulders: {mounds['reported']} of {mounds['total']}")
    around = (rep.get("tof") or {}).get("rock_around")
    if around:
        lines.append(f"tof: false boulders on walls, roof or brow: {around['false_boulders_on_it']} "
                     f"(in {around['frames']} frames that show them)")
    for k, v in ((rep.get("tof") or {}).get("dimensions") or {}).items():
        if v["n"]:
            lines.append(f"tof: dimensions {k}: median error {v['median_abs_rel_err']:.3f} "
                         f"(signed {v['median_signed_rel_err']:+.3f}, {v['n']} dimensions)")
    occ = (rep.get("tof") or {}).get("occlusion")
    if occ:
        lines.append(f"tof: flagged occluded: {occ['hidden_flagged']} of {occ['hidden']} partly hidden boulders, "
                     f"{occ['clear_flagged']} of {occ['clear']} others")
    return "\n".join(lines)
