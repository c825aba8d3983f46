"""TOF part of ``rockcat eval``: boulders matched by point-footprint IoU >= 0.5.

Domain: boulders at least ``min_size_m`` (largest truth dimension of the exposed part)
with at least ``min_exposed`` of their surface exposed and at least
``min_visible_points`` points seen by the sensor (a boulder hidden behind others is
not observable by any method); dirt mounds are not boulders —
reporting one is a false positive. An unmatched detection is a false positive of
the domain when its own largest dimension (``length_m``) is at least ``min_size_m``:
a detection measured smaller is not a claim of an oversize boulder (the query a
user runs is ``WHERE length_m >= 0.4``; the rover evaluation treats widths the same
way). The subset ``all detections, any size`` counts every unmatched detection, as
a check on that rule; ``all, dirt mounds not counted`` leaves reported mounds out
(what the paper's geometric method, blind to material, can reach; the mound line of
the report says how many were reported); ``clear view`` holds the boulders that are
none of the hard cases below (recall only, like them: their precision, F1 and false
positives are None). Where the truth marks the rock around the pile (``not_pile``: a
drawpoint's walls, roof and brow, a machine part in view), ``rock_around`` counts the false positives lying
mostly on it. Hard cases reported separately: nearly flush
(embedded > 45 %), seen edge-on (fewer visible points than half of what the boulder
would show alone: visible / alone < 0.5) and far (range > ``far_m``, 4 m: the SR4030
measures to 5 m, unambiguous at its 30 MHz modulation; from 4 m its pixels lie 1.7 cm
apart and the range noise passes 1 cm).
"""

from __future__ import annotations

import json

import numpy as np

from rockcat.tally import Tally

HIDDEN_SHARE = 0.9  # truth: a boulder showing under this share of what it would show alone is partly hidden
ANY_SIZE = "all detections, any size"
NO_MOUNDS = "all, dirt mounds not counted"
CLEAR = "clear view (none of the hard cases)"


MIN_SIZE_M, MIN_EXPOSED, MIN_VISIBLE_POINTS = 0.4, 0.3, 20  # the domain: oversize, exposed, seen


def in_domain(b: dict, min_size_m: float = MIN_SIZE_M, min_exposed: float = MIN_EXPOSED,
              min_visible_points: int = MIN_VISIBLE_POINTS) -> bool:
    """Return whether truth boulder ``b`` (not a mound) is one the evaluation counts: at
    least ``min_size_m`` across its exposed part, ``min_exposed`` of it exposed and
    ``min_visible_points`` of it seen."""
    return (b["dims_m"][0] >= min_size_m and b["exposed_fraction"] >= min_exposed
            and len(b["point_indices"]) >= min_visible_points)


def _iou(a: set[int], b: set[int]) -> float:
    return len(a & b) / max(len(a | b), 1)


def evaluate_tof(files, by_scene, scenes, min_size_m: float = MIN_SIZE_M, min_exposed: float = MIN_EXPOSED,
                 min_visible_points: int = MIN_VISIBLE_POINTS, far_m: float = 4.0,
                 beyond_m: float = 7.5) -> dict:
    """Return per-subset tallies and the median principal-dimension error. Recall alone
    is reported for the hard subsets: nearly flush, partly hidden or edge-on, farther than
    ``far_m`` and farther than ``beyond_m`` (m; an SR4030's pixels span 3.2 cm and its
    range noise is 1.4 cm there: about its reach for boulders of 0.4-0.6 m)."""
    tallies: dict[str, Tally] = {}
    far = f"far (> {far_m:g} m)"
    beyond = f"beyond {beyond_m:g} m"
    dim_err: list[float] = []
    # by what the catalogue says of each dimension: across the line of sight with the whole
    # outline in view (signed), across with part of it hidden or out of frame (signed), the depth
    dims_by: dict[str, list[float]] = {"across, outline in view": [], "across, outline cut": [], "depth": []}
    occlusion = {"hidden_flagged": 0, "hidden": 0, "clear_flagged": 0, "clear": 0}
    mound_reported = mound_total = 0
    around_fp = around_frames = 0  # false positives on the rock around the pile; frames that show it

    def add(key, t):
        tallies.setdefault(key, Tally()).add(t)

    for f in files:
        t = json.loads(f.read_text())
        sid = t["scene_id"]
        if scenes[scenes.scene_id == sid].empty:
            continue
        dets = by_scene.get(sid)
        det_sets = [set(np.asarray(p, int).tolist()) for p in dets.point_indices] if dets is not None else []
        rows = list(dets.itertuples()) if dets is not None else []
        det_dims = [sorted([r.length_m, r.width_m, r.height_m], reverse=True) for r in rows]
        det_depth = [getattr(r, "depth_dimension", None) for r in rows]
        det_occluded = [getattr(r, "occluded", None) for r in rows]
        det_cut = [o is True or r.at_image_border is True for o, r in zip(det_occluded, rows)]
        used: set[int] = set()
        around = set()
        for kind, idx in (t.get("not_pile") or {}).items():
            if kind != "floor":
                around.update(idx)
        around_frames += bool(around)
        for b in sorted(t["boulders"], key=lambda b: -len(b["point_indices"])):
            truth = set(b["point_indices"])
            best, bj = 0.0, -1
            for j, d in enumerate(det_sets):
                if j in used:
                    continue
                v = _iou(truth, d)
                if v > best:
                    best, bj = v, j
            matched = best >= 0.5
            if matched:
                used.add(bj)
            if b["mound"]:
                mound_total += 1
                if matched:
                    mound_reported += 1
                    add("all", Tally(fp=1))
                    add(ANY_SIZE, Tally(fp=1))
                continue
            if not in_domain(b, min_size_m, min_exposed, min_visible_points):
                continue
            one = Tally(tp=1) if matched else Tally(fn=1)
            if matched:
                td = b["dims_m"]
                errs = [abs(a - e) / e for a, e in zip(det_dims[bj], td) if e > 0]
                dim_err.extend(errs)
                one.width_err.append(float(np.median(errs)))
                for name, a, e in zip(("length_m", "width_m", "height_m"), det_dims[bj], td):
                    if e > 0 and np.isfinite(a):
                        key = "depth" if name == det_depth[bj] else (
                            "across, outline cut" if det_cut[bj] else "across, outline in view")
                        dims_by[key].append((a - e) / e)
                hidden = bool(b["pixels_alone"]) and b["visible_points"] / b["pixels_alone"] < HIDDEN_SHARE
                if det_occluded[bj] is not None:
                    k = "hidden" if hidden else "clear"
                    occlusion[k] += 1
                    occlusion[k + "_flagged"] += bool(det_occluded[bj])
            hard = [k for k, is_hard in (
                ("nearly flush", b["flush"]),
                ("partly hidden / edge-on", b["pixels_alone"] and b["visible_points"] / b["pixels_alone"] < 0.5),
                (far, b["range_m"] > far_m), (beyond, b["range_m"] > beyond_m)) if is_hard]
            for k in ["all", ANY_SIZE, NO_MOUNDS] + (hard or [CLEAR]):
                add(k, one)
        for j in range(len(det_sets)):
            if j not in used:
                add(ANY_SIZE, Tally(fp=1))
                if not det_dims[j][0] < min_size_m:  # an unmeasured (NaN) detection counts too
                    add("all", Tally(fp=1))
                    add(NO_MOUNDS, Tally(fp=1))
                    around_fp += bool(around) and len(det_sets[j] & around) > 0.5 * len(det_sets[j])
    recall_only = [CLEAR, "nearly flush", "partly hidden / edge-on", far, beyond]  # subsets of the truth
    order = ["all", ANY_SIZE, NO_MOUNDS] + recall_only
    out = {k: tallies[k].report() for k in order if k in tallies}
    for k, v in out.items():
        v["median_dim_rel_err"] = v.pop("median_width_rel_err")
        v.pop("median_height_rel_err", None)
        if k in recall_only:  # no detection is attributed to them: no precision to report
            v["fp"], v["precision"], v["f1"] = None, None, None
    out["median_principal_dim_rel_err"] = float(np.median(dim_err)) if dim_err else None
    out["mounds"] = {"total": mound_total, "reported": mound_reported}
    out["dimensions"] = {k: {"n": len(v), "median_abs_rel_err": float(np.median(np.abs(v))) if v else None,
                             "median_signed_rel_err": float(np.median(v)) if v else None}
                         for k, v in dims_by.items()}
    if occlusion["hidden"] + occlusion["clear"]:
        out["occlusion"] = occlusion
    if around_frames:
        out["rock_around"] = {"frames": around_frames, "false_boulders_on_it": around_fp}
    return out
