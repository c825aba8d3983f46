"""``tof/shape``: flat-face extension and boulder measurements (McKinnon & Marshall sec. 4.4).

Flat-face extension: a boulder grows into neighbouring unassigned coarse points
(within ``jump_voxels`` x the coarse voxel) whose normal agrees by more than
``normal_agreement`` with the mean face normal of the boulder points next to them (a
flat face cut off by the curvature score), repeated until nothing changes; never over
the points of a candidate the intensity test rejected (``dirt``, since 1.5), nor over the
rock around the pile (``not_pile`` of ``tof/preprocess``, since 1.8). A grown
point carries the face normal it was admitted on, not its own: compared with its own
normal, growth could turn ~4 degrees per step over a smoothly curving pile (inside the
8-degree test each time) and run away over it — on the synthetic sets a 0.45 m
boulder grew from 757 to 1,962 points. An extension that
leaves a boulder a sheet (smallest principal extent under ``min_flatness`` of its
largest: it ran out onto the pile's surface, see tof/classify) is undone.

Per boulder, from its loaded points (sensor frame, metres): ``point_indices``
(row-major into the raw organized frame), the 3D centroid, ``range_m`` from the
sensor, the three principal dimensions of its oriented bounding box (PCA axes,
1st-99th percentile extents; ``length_m`` >= ``width_m`` >= ``height_m``,
``diameter_m`` = the middle one) — with ``mirror_hidden`` the silhouette's two extents
and the depth along the line of sight doubled, as if the hidden back mirrored the
front, up to the silhouette's longest extent (``completed_dims``; the visible
surface's own box is a lower bound, 45 % short in its third dimension on the
synthetic piles, the completed one 10 %; since 1.6 the doubled depth no longer makes a
fragment's receding top face a phantom length: of the 43 false positives of a
fragment-pile set, 23 measured under 0.4 m visibly), ``volume_m3`` = convex-hull volume of the visible
points — a lower bound, since only the visible surface is seen — the mean score, the
point count (``area_px``), the feature size it was found at, and its footprint in the
organized image (bounding box, centroid, boundary polygon). Before it is measured, a
boulder of an organized frame takes the pixels of its limb that the segmentation left
out (``outline_ring``, ``tof/outline.py``, since 1.10).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr
from scipy import ndimage as ndi
from scipy import sparse
from scipy.spatial import ConvexHull, QhullError

from rockcat.plugin import Stage
from rockcat.plugins.rover.shape import _boundary
from rockcat.plugins.tof.frame_border import view_border
from rockcat.plugins.tof.neighbours import pairs_within
from rockcat.plugins.tof.outline import outline_ring
from rockcat.plugins.tof.pixel_grid import pixel_pitch_rad, range_image
from rockcat.plugins.tof.scatter import MAX_INCIDENCE_DEG


@dataclass(frozen=True)
class ShapeParams:
    """Flat-face extension and measurement options."""

    normal_agreement: float = field(default=0.99, metadata={"help": "face growth: normal dot mean normal above"})
    jump_voxels: float = field(default=2.5, metadata={"help": "face growth link distance (x coarse voxel)"})
    max_passes: int = field(default=50, metadata={"help": "face growth passes at most"})
    min_flatness: float = field(default=0.25, metadata={"help": "undo an extension leaving the boulder flatter (0: off)"})
    mirror_hidden: bool = field(default=True, metadata={"help": "dimensions: complete the unseen back by mirroring"})
    occlusion_jump_m: float = field(default=0.05, metadata={"help": "occlusion: a pixel beside the outline this much nearer hides part of it (m)"})
    occluded_min_share: float = field(default=0.2, metadata={"help": "occlusion: a boulder is partly hidden when this share of its outline is"})
    add_pixel_pitch: bool = field(default=True, metadata={"help": "dimensions across the line of sight: add one pixel's footprint (the outermost points are pixel centres)"})
    outline_ring: bool = field(default=True, metadata={"help": "organized frames: add to each boulder the pixels of its limb, a little farther than its edge and with a jump past them (tof/outline.py)"})
    edge_on_ratio: float = field(default=1 / 3, metadata={"help": "a silhouette narrower than this share of its length is a slab seen on edge: its depth is a lower bound (0: never)"})
    max_incidence_deg: float = field(default=MAX_INCIDENCE_DEG, metadata={"help": "outline ring: the steepest incidence a surface is seen at (deg), which bounds the range step between its neighbouring pixels"})


def extend_faces(pts: np.ndarray, nrm: np.ndarray, label: np.ndarray, link: float, agree: float, passes: int,
                 blocked: np.ndarray | None = None) -> np.ndarray:
    """Return labels after flat-face extension (see the module docstring); no boulder
    grows over the ``blocked`` points (dirt the intensity test found, the rock around the pile)."""
    n = len(pts)
    i, j = pairs_within(pts, link)
    adj = sparse.csr_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
    label = label.copy()
    ref = nrm.copy()  # the face normal each boulder point carries: its own, or the one it grew on
    for _ in range(passes):
        grown = 0
        for b in range(1, int(label.max()) + 1):
            m = (label == b).astype(float)
            cnt = adj @ m
            sums = adj @ (ref * m[:, None])
            cand = (label == 0) & (cnt > 0)
            if blocked is not None:
                cand &= ~blocked
            if not cand.any():
                continue
            mean = sums[cand] / np.maximum(np.linalg.norm(sums[cand], axis=1, keepdims=True), 1e-12)
            ok = np.einsum("ij,ij->i", nrm[cand], mean) > agree
            idx = np.flatnonzero(cand)[ok]
            label[idx] = b
            ref[idx] = mean[ok]
            grown += idx.size
        if grown == 0:
            break
    return label


def _principal_extents(P: np.ndarray) -> tuple[np.ndarray, list[float]]:
    """Return the principal axes of points ``P`` (rows of a 3 x 3 array) and the points'
    extent along each (m): the 1-99 % range of their projections."""
    c = P.mean(axis=0)
    _, _, vt = np.linalg.svd(P - c, full_matrices=False)
    proj = (P - c) @ vt.T
    return vt, (np.percentile(proj, 99, axis=0) - np.percentile(proj, 1, axis=0)).tolist()


def principal_dims(P: np.ndarray) -> list[float]:
    """Return the extents (m) of points along their principal axes, largest first: the
    1-99 % range of the projections (an oriented bounding box robust to stray points)."""
    out = sorted(_principal_extents(P)[1], reverse=True)
    return out + [0.0] * (3 - len(out))


DIM_NAMES = ("length_m", "width_m", "height_m")  # the principal dimensions, largest first


@dataclass(frozen=True)
class Dimensions:
    """A boulder's principal dimensions as measured from one viewpoint."""

    dims: list[float]  # metres, largest first (length, width, height)
    depth_dimension: str  # which of DIM_NAMES lies along the line of sight
    depth_seen_m: float  # the visible extent along the line of sight: a lower bound of that dimension


def completed_dims(P: np.ndarray, pitch_m: float = 0.0) -> Dimensions:
    """Return the principal dimensions of a boulder's exposed solid from its visible
    points ``P`` (sensor at the origin). Across the line of sight the sensor sees the
    whole silhouette: its extents along its principal axes (1-99 % ranges of the points
    projected on the plane perpendicular to the mean line of sight). Along the line of
    sight it sees the front only: for a blocky fragment the back is about the front's
    mirror image about the silhouette plane (through the 95th percentile of the depths,
    where the surface turns away), so the depth is twice the visible one — at most the
    silhouette's longest extent: a face receding along the line of sight (a fragment's
    top seen at a grazing angle) would otherwise double into a length the rock does not
    have. ``pitch_m`` (one pixel's footprint at the boulder's range) is added to each
    extent across the line of sight: the outermost points are pixel centres, half a pixel
    inside the outline on either side."""
    v = P.mean(axis=0)
    v = v / np.linalg.norm(v)
    d = P @ v
    across = [e + pitch_m for e in principal_dims(P - np.outer(d, v))[:2]]
    seen = float(np.percentile(d, 95) - np.percentile(d, 1))
    depth = min(2.0 * seen, across[0])
    dims = sorted([depth, *across], reverse=True)
    return Dimensions(dims, DIM_NAMES[dims.index(depth)], seen)


def visible_dims(P: np.ndarray, pitch_m: float = 0.0) -> Dimensions:
    """Return the principal dimensions of the visible points ``P`` themselves
    (:func:`principal_dims`, sensor at the origin), the one along the line of sight
    being the principal axis nearest the mean line of sight; ``pitch_m`` is added to the
    other two (:func:`completed_dims`)."""
    vt, ext = _principal_extents(P)
    c = P.mean(axis=0)
    k = int(np.argmax(np.abs(vt @ (c / np.linalg.norm(c)))))
    ext = [e + (pitch_m if i != k else 0.0) for i, e in enumerate(ext)]
    dims = sorted(ext, reverse=True)
    return Dimensions(dims, DIM_NAMES[dims.index(ext[k])], float(ext[k]))


def occluded_share(range_img: np.ndarray, mask: np.ndarray, jump_m: float) -> float:
    """Return the share of the pixels just outside a boulder (``mask``; those of its
    outline's 8-neighbours that have a range) lying nearer the sensor by more than
    ``jump_m`` than every boulder pixel next to them: the outline where something in
    front hides part of the boulder. A boulder resting on the pile meets it without a
    step (the pile's own range changes by a few centimetres a pixel where it is seen
    obliquely, hence one pixel and not more); flying and mixed pixels at its outline lie
    between it and what is behind it, never nearer. ``range_img`` in metres (NaN: no
    return)."""
    ring = ndi.binary_dilation(mask, structure=np.ones((3, 3), bool)) & ~mask & np.isfinite(range_img)
    n = int(ring.sum())
    if n == 0:
        return 0.0
    nearest = ndi.minimum_filter(np.where(mask, range_img, np.inf), size=3)
    return float((ring & (range_img < nearest - jump_m)).sum()) / n


def lower_bounds(d: Dimensions, cut: bool, mirrored: bool, edge_on_ratio: float = 0.0) -> str:
    """Return which of the dimensions are lower bounds, joined by commas ("none"): the
    silhouette's two when part of it is out of view (``cut``: hidden behind something in
    front, or beyond the frame's border); the depth when it is the visible depth alone
    (not ``mirrored``), or when the silhouette is narrower than ``edge_on_ratio`` of its
    length: a slab seen on its edge, whose breadth lies along the line of sight, hidden,
    where mirroring the visible edge cannot give it."""
    across = sorted((v for v, n in zip(d.dims, DIM_NAMES) if n != d.depth_dimension), reverse=True)
    edge_on = len(across) == 2 and across[0] > 0 and across[1] < edge_on_ratio * across[0]
    hidden = not mirrored or edge_on
    out = [n for n in DIM_NAMES if (cut and n != d.depth_dimension) or (hidden and n == d.depth_dimension)]
    return ",".join(out) or "none"


def _with_outline(point_label: np.ndarray, range_img: np.ndarray, raw: np.ndarray, cop: np.ndarray,
                  blocked: np.ndarray, slope_per_m: float) -> np.ndarray:
    """Return the points' boulder labels with each boulder's outline ring added
    (:func:`outline_ring`); a point of dirt or of the rock around the pile (``blocked``
    coarse points) joins no boulder."""
    h, w = range_img.shape
    label = np.zeros(h * w, point_label.dtype)
    label[raw] = point_label
    free = np.zeros(h * w, bool)
    free[raw] = ~np.where(cop >= 0, blocked[np.maximum(cop, 0)], False)
    return outline_ring(label.reshape(h, w), range_img, free.reshape(h, w), slope_per_m).ravel()[raw]


def run(state: xr.Dataset, p: ShapeParams) -> xr.Dataset:
    pts = state["cxyz"].values.astype(np.float64)
    nrm = state["cnormal"].values.astype(np.float64)
    link = p.jump_voxels * float(state.attrs.get("coarse_voxel_m", 0.03))
    before = state["boulder"].values
    blocked = np.zeros(len(pts), bool)
    for name in ("dirt", "not_pile"):  # no growth over rejected dirt or the rock around the pile
        if name in state:
            blocked |= state[name].values.astype(bool)
    label = extend_faces(pts, nrm, before, link, p.normal_agreement, p.max_passes, blocked)
    if p.min_flatness > 0:
        for b in range(1, int(label.max()) + 1):
            grown = label == b
            if grown.sum() > (before == b).sum() and grown.sum() >= 4:
                dims = principal_dims(pts[grown])
                if dims[2] < p.min_flatness * dims[0]:
                    label[grown & (before != b)] = 0
    cop = state["coarse_of_point"].values
    point_label = np.where(cop >= 0, label[np.maximum(cop, 0)], 0).astype(np.int32)
    xyz = state["xyz"].values.astype(np.float64)
    raw = state["raw_index"].values
    width, height = int(state.attrs["width"]), int(state.attrs["height"])
    k = int(label.max())
    cols: dict[str, list] = {c: [] for c in (
        "point_indices", "x_m", "y_m", "z_m", "range_m", "length_m", "width_m", "height_m", "diameter_m",
        "volume_m3", "area_px", "bbox_row_min", "bbox_col_min", "bbox_row_max", "bbox_col_max", "centroid_row",
        "centroid_col", "boundary_rows", "boundary_cols", "at_image_border", "feature_size_m", "score", "method",
        "depth_dimension", "depth_seen_m", "occluded", "lower_bounds")}
    # the frame's border: its outer pixels, or an unorganized frame's field-of-view rectangle
    edge = None if height > 1 else view_border(xyz)
    range_img = None
    ifov = (float(state.attrs["pixel_pitch_rad"]) if "pixel_pitch_rad" in state.attrs
            else pixel_pitch_rad(xyz, raw, width, height))  # measured by tof/preprocess
    if height > 1:  # an organized frame: what lies beside each boulder in the picture
        range_img = range_image(xyz, raw, width, height)
        if p.outline_ring and ifov > 0:
            point_label = _with_outline(point_label, range_img, raw, cop, blocked, ifov * np.tan(np.radians(p.max_incidence_deg)))
    for b in range(1, k + 1):
        sel = point_label == b
        P = xyz[sel]
        idx = np.sort(raw[sel]).astype(np.int32)
        c = P.mean(axis=0)
        mirrored = p.mirror_hidden and len(P) >= 4
        pitch = float(np.linalg.norm(c)) * ifov if p.add_pixel_pitch else 0.0
        dm = completed_dims(P, pitch) if mirrored else visible_dims(P, pitch)
        dims = dm.dims
        try:
            vol = float(ConvexHull(P).volume) if len(P) >= 4 else float("nan")
        except QhullError:
            vol = float("nan")
        rows, cols_ = idx // width, idx % width
        mask = np.zeros((height, width), bool)
        mask[rows, cols_] = True
        r0, r1, c0, c1 = rows.min(), rows.max(), cols_.min(), cols_.max()
        br, bc = _boundary(mask[r0:r1 + 1, c0:c1 + 1], 256)
        border = bool(edge[sel].any()) if edge is not None else bool(r0 == 0 or c0 == 0 or r1 == height - 1 or c1 == width - 1)
        occluded = None
        if range_img is not None:
            a0, a1, b0, b1 = max(r0 - 3, 0), min(r1 + 4, height), max(c0 - 3, 0), min(c1 + 4, width)
            share = occluded_share(range_img[a0:a1, b0:b1], mask[a0:a1, b0:b1], p.occlusion_jump_m)
            occluded = share >= p.occluded_min_share
        for name, v in (("point_indices", idx), ("x_m", c[0]), ("y_m", c[1]), ("z_m", c[2]),
                        ("range_m", float(np.linalg.norm(c))), ("length_m", dims[0]), ("width_m", dims[1]),
                        ("height_m", dims[2]), ("diameter_m", dims[1]), ("volume_m3", vol), ("area_px", int(sel.sum())),
                        ("bbox_row_min", int(r0)), ("bbox_col_min", int(c0)), ("bbox_row_max", int(r1)),
                        ("bbox_col_max", int(c1)), ("centroid_row", float(rows.mean())), ("centroid_col", float(cols_.mean())),
                        ("boundary_rows", br + r0), ("boundary_cols", bc + c0),
                        ("at_image_border", border),
                        ("depth_dimension", dm.depth_dimension), ("depth_seen_m", dm.depth_seen_m),
                        ("occluded", occluded), ("lower_bounds", lower_bounds(dm, border or bool(occluded), mirrored, p.edge_on_ratio)),
                        ("feature_size_m", float(state["boulder_size"].values[b - 1])),
                        ("score", float(state["boulder_score"].values[b - 1])), ("method", "oversize")):
            cols[name].append(v)
    out = {}
    for name, vals in cols.items():
        if name in ("point_indices", "boundary_rows", "boundary_cols", "method", "depth_dimension", "lower_bounds",
                    "occluded"):
            arr = np.empty(k, dtype=object)
            arr[:] = vals if k else []
        elif name == "at_image_border":
            arr = np.asarray(vals, bool)
        else:
            arr = np.asarray(vals, float if name not in ("area_px",) else np.int64)
        out[name] = (("rock",), arr)
    return state.assign(out).assign(point_label=(("point",), point_label)).assign_attrs(frame="SENSOR_FRAME")


STAGE = Stage(name="mm-shape", slot="tof/shape", version="1.10", params=ShapeParams, run=run,
              doc="flat-face extension; the limb's pixels; OBB dimensions, convex-hull volume (lower bound), raw-frame indices",
              requires=("xyz", "raw_index", "cxyz", "cnormal", "coarse_of_point", "boulder_size", "boulder_score",
                        "attrs.width", "attrs.height"),
              uses=("dirt", "not_pile", "attrs.coarse_voxel_m", "attrs.pixel_pitch_rad"),
              provides=("point_label", "point_indices", "method", "area_px", "bbox_row_min", "bbox_col_min",
                        "bbox_row_max", "bbox_col_max", "centroid_row", "centroid_col", "boundary_rows",
                        "boundary_cols", "at_image_border", "x_m", "y_m", "z_m", "range_m", "width_m", "height_m",
                        "length_m", "diameter_m", "volume_m3", "feature_size_m", "depth_dimension", "depth_seen_m",
                        "occluded", "lower_bounds"))
