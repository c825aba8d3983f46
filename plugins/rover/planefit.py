"""``rover/plane-fit``: targeted ground planes under objects (Di et al. sec. 2.3).

For each large object and shadow (and, with ``fit_small``, each small-rock candidate):
its bounding rectangle expanded to twice its width and height; least squares
Z = A X + B Y + C over the valid XYZ points inside; three refits on the points under
the plane; pixels more than the height threshold above it (perpendicular distance,
eq. 4) are rock pixels, and their connected components that overlap the object
become range-based rock candidates.

Beyond the paper, each documented and switchable:

* the datum: after the refits the plane keeps its orientation but is moved to the
  median height of the rectangle (the ground; see ``ground.recentre``) — the refits
  alone sink it under the ground's lower envelope, and the 2 cm threshold would then
  flag the ground itself.
* ``fit_small`` (off by default) — small candidates get the same targeted fit and
  elevation test. Before the scene ground model existed this was how most rocks got
  a range footprint; with it, the extra ~3,000 fits per scene added nothing on the
  diagnosed synthetic set (F1 0.752 vs 0.751), cost precision on the held-out one
  (0.636 vs 0.653) and ~1 s per scene.
* ``noise_sigmas`` — the threshold is max(``min_height_m``, k x the robust noise of
  the ground heights in the rectangle): 2 cm is below stereo noise beyond a few
  metres, and noise must not become rocks. Components then grow by hysteresis into
  pixels above max(``min_height_m``/2, ``low_sigmas`` x noise) — the rock's base —
  unless that reaches the rectangle's border or triples them.
* a component that reaches the border of the expanded rectangle (not the image's) is
  terrain, not a rock: the rectangle was grown around the object to contain it.
* every object also gets an elevation test for the merge stage: the mean height of
  its pixels above the median of the rest of the rectangle (the plane, pushed down by
  the refits, is biased low), in units of its standard error — the ground noise
  sigma over sqrt(N / ``corr_px``), stereo errors being correlated over about a
  correlation window. ``object_z`` holds that z score per pixel of each object and
  ``object_resolvable`` whether range could have seen a rock of the object's size
  (a plausible height, half its metric width, above 3 standard errors). An object
  whose mean rise is under ``min_aspect`` times its width is a terrain swell, not a
  rock (rocks stand 0.25-0.5 of their width above the ground), and scores z <= 0.

* ``split_touching`` — touching rocks make one component; it is split by a
  watershed of the heights from its peaks (h-maxima with ``split_prominence`` x the
  detection threshold as prominence: 1.5 noise levels with the 3-sigma threshold);
  adjacent basins are joined again unless the saddle between them dips by that
  prominence and by ``dip_fraction`` of the lower peak, so touching rocks (which
  meet near the ground) separate while one rock's facets and noisy top stay whole.
* ``ground_window_m`` — the same test also runs against a metric ground model of the
  whole scene (``terrain.ground_model``: local planes fitted with the same refits on
  a grid of ``ground_window_m`` squares in X-Y, blended between nodes), with the
  scene's own range-dependent noise, so that rocks mean shift merged into the
  background, or that fill their own rectangle, are found too. The model covers the
  points within ``ground_max_range_m`` (40 m: Navcam range error there is of the
  order of a metre, and merge drops rocks beyond 30 m; raise both together). A
  component there is dropped when its metric extent exceeds ``max_rock_m`` (a ground-model failure on a
  ridge) or when its top (95th percentile height) is under ``min_top_aspect`` times
  its width across the line of sight (a swell: rocks stand about half their diameter
  high, Golombek et al. 2003). The model has two scales (``terrain`` explains them):
  ``ground_window_m`` squares of 0.85 m follow the soil between rocks, and
  ``ground_coarse_window_m`` squares of 1.55 m take over where the fine ground stands
  more than ``ground_max_rise_m`` (5 cm, the merge stage's minimum relief) above the
  coarse one, i.e. on a boulder. The window sizes were measured in sessions 12 and 13
  (README, docs/quality.md).
* ``cut_min_slope`` — a model component that the top border of the image cuts (a
  downward-looking view: the rock's top lies beyond the border) shows only a rock's
  base and front face, low for its width; it is kept when that face is steep
  (``front_slope``: rise per horizontal run, median over columns, at least 0.25 —
  14 degrees; a rock's face stands at 45 degrees or more, a swell of soil at a few).
* ``core_levels`` — a model component that passes is cut to its most compact
  protrusion (``protruding_core``): a rock on a swell of soil the model does not
  follow rises above the swell more steeply for its width than the swell does, so the
  component is sliced at levels up to ``core_max_fraction`` of its top and the level
  set holding its highest pixel with the steepest rise (by ``core_gain`` over lower
  ones, at most ``core_max_share`` of the component) is kept. A rock alone stays
  whole (measured in session 14, docs/quality.md).

Scenes without XYZ pass through unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba as nb
import numpy as np
import xarray as xr
from scipy import ndimage as ndi

from rockcat import state_attrs
from rockcat.plugin import Stage
from rockcat.plugins.rover.extrema import h_maxima
from rockcat.plugins.rover.ground import expanded_rect, fit_ground, recentred_heights
from rockcat.plugins.rover.pixels import scaled
from rockcat.plugins.rover.terrain import GROUND_DEFAULTS, GroundModel, GroundParams, ground_model


@dataclass(frozen=True)
class PlaneFitParams:
    """Targeted plane-fit parameters (Di et al.'s: expand, refits, min_height_m; the rest ours)."""

    expand: float = field(default=2.0, metadata={"help": "rectangle growth factor (x width and height)"})
    refits: int = field(default=3, metadata={"help": "refits using only points under the plane"})
    min_height_m: float = field(default=0.02, metadata={"help": "rock pixel: height above the plane at least (m)"})
    min_points: int = field(default=30, metadata={"help": "valid XYZ points needed for a fit"})
    min_component_px: int = field(default=20, metadata={"help": "smallest rock component kept (full-resolution px)", "pixel_power": 2})
    fit_small: bool = field(default=False, metadata={"help": "also fit under small candidates"})
    noise_sigmas: float = field(default=3.0, metadata={"help": "threshold >= this x robust ground noise (0: off)"})
    low_sigmas: float = field(default=1.5, metadata={"help": "hysteresis: grow components above this x noise"})
    max_overlap: float = field(default=0.3, metadata={"help": "a component overlapping kept ones more is a duplicate"})
    corr_px: float = field(default=25.0, metadata={"help": "pixels over which stereo errors are correlated"})
    min_aspect: float = field(default=0.1, metadata={"help": "elevated object: mean rise >= this x its width"})
    min_top_aspect: float = field(default=0.2, metadata={"help": "ground-model rock: top >= this x its width"})
    ground_window_m: float = field(default=GROUND_DEFAULTS["window_m"], metadata={"help": "scene ground model: window side (m, whole ground cells); 0 off"})
    ground_coarse_window_m: float = field(default=GROUND_DEFAULTS["coarse_window_m"], metadata={"help": "scene ground model: coarse window side (m, whole ground cells); 0 one scale"})
    ground_max_rise_m: float = field(default=GROUND_DEFAULTS["max_rise_m"], metadata={"help": "scene ground model: fine ground at most this above the coarse (m)"})
    ground_step_m: float = field(default=GROUND_DEFAULTS["step_m"], metadata={"help": "scene ground model: node spacing (m)"})
    ground_cell_m: float = field(default=GROUND_DEFAULTS["cell_m"], metadata={"help": "scene ground model: X-Y cell (m)"})
    ground_max_range_m: float = field(default=GROUND_DEFAULTS["max_range_m"], metadata={"help": "scene ground model: points farther are not modelled (m)"})
    max_rock_m: float = field(default=3.0, metadata={"help": "ground-model component wider than this: terrain"})
    split_touching: bool = field(default=True, metadata={"help": "split components at significant height saddles"})
    split_prominence: float = field(default=0.5, metadata={"help": "touching split: peaks rise this x the detection threshold"})
    dip_fraction: float = field(default=0.25, metadata={"help": "touching split: saddle dips this x the lower peak"})
    cut_min_slope: float = field(default=0.25, metadata={"help": "a component cut by the top border: its face rises at least this per horizontal run (0: off)"})
    core_levels: int = field(default=7, metadata={"help": "rock core: levels from the threshold to core_max_fraction x the top (0: off)"})
    core_max_fraction: float = field(default=0.65, metadata={"help": "rock core: highest level, x the component's top"})
    core_gain: float = field(default=1.1, metadata={"help": "rock core: a level set must protrude this x more compactly"})
    core_max_share: float = field(default=0.7, metadata={"help": "rock core: at most this share of the component"})


def split_touching(comp: np.ndarray, h: np.ndarray, prominence: float, min_px: int,
                   dip_fraction: float = 0.25) -> list[np.ndarray]:
    """Split a component holding several touching rocks. The heights are flooded
    (watershed) from their peaks (h-maxima of ``prominence`` metres, the noise-level
    detection threshold); two adjacent basins stay one rock unless the saddle between
    them dips by at least ``dip_fraction`` of the lower peak's height as well —
    touching rocks meet low, near the ground, while the facets and bumps of one rock
    dip a little way from its top. ``comp`` and ``h`` are crops of the same shape;
    returns masks of that shape (the component unchanged when it is one rock)."""
    from skimage.segmentation import watershed

    if comp.sum() < 2 * min_px:
        return [comp]
    sub = np.where(comp, np.nan_to_num(h, nan=0.0), 0.0)
    peaks = h_maxima(np.round(sub * 1000).astype(np.int32), max(int(prominence * 1000), 1))  # in mm
    markers, n = ndi.label(peaks & comp)
    if n <= 1:
        return [comp]
    lab = watershed(-sub, markers, mask=comp)
    top = np.full(n + 1, -np.inf)
    np.maximum.at(top, lab.ravel(), sub.ravel())  # each basin's peak (every basin holds its marker)
    # saddles: the highest pass between each pair of adjacent basins (4-neighbours)
    saddle: dict[tuple[int, int], float] = {}
    for a, b, ha, hb in ((lab[:, :-1], lab[:, 1:], sub[:, :-1], sub[:, 1:]), (lab[:-1], lab[1:], sub[:-1], sub[1:])):
        edge = (a != b) & (a > 0) & (b > 0)
        for i, j, v in zip(a[edge], b[edge], np.minimum(ha[edge], hb[edge])):
            key = (min(i, j), max(i, j))
            if v > saddle.get(key, -np.inf):
                saddle[key] = float(v)
    parent = list(range(n + 1))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for (i, j), v in sorted(saddle.items(), key=lambda kv: -kv[1]):  # highest passes first
        ri, rj = find(i), find(j)
        if ri == rj:
            continue
        low = min(top[ri], top[rj])
        if low - v < max(prominence, dip_fraction * low):
            parent[rj] = ri
            top[ri] = max(top[ri], top[rj])
    roots = np.array([find(i) for i in range(n + 1)])
    merged = roots[lab]
    parts = [merged == r for r in np.unique(roots[1:]) if (merged == r).sum() >= min_px]
    return parts if len(parts) > 1 else [comp]


def across_extent(pts: np.ndarray, camera_c: np.ndarray) -> float:
    """Width (m) of a rock's points across the line of sight: the 2-98 % range of their
    horizontal positions perpendicular to the camera-to-rock direction. Stereo range
    error lies along the line of sight (tens of centimetres at 15 m) and mixed pixels
    at the outline fall far behind or in front; neither widens this measure."""
    if len(pts) < 2:
        return 0.0
    c = np.asarray(camera_c, float)
    return float(_extent_across(np.ascontiguousarray(pts[:, :2], dtype=np.float64), c[0], c[1]))


def protrudes(heights: np.ndarray, pts: np.ndarray, camera_c: np.ndarray, min_top_aspect: float,
              max_width_m: float = np.inf) -> bool:
    """Return True when points with these heights (m) form a compact protrusion: their
    top (95th percentile height) at least ``min_top_aspect`` x their width across the
    line of sight, and that width at most ``max_width_m`` (rocks stand about half their
    diameter high, Golombek et al. 2003; a swell or a ridge does not)."""
    span = across_extent(pts, camera_c)
    return span <= max_width_m and float(np.percentile(heights, 95)) >= min_top_aspect * span


def front_slope(rr: np.ndarray, cc: np.ndarray, h: np.ndarray, xyz: np.ndarray, camera_c: np.ndarray) -> float:
    """Return the median over image columns of a component's rise per horizontal run
    (dimensionless, m / m) between its lowest and its highest row in each column: the
    steepness of the face the camera sees (a rock's front face: about 1 or more; a
    swell of soil: a few hundredths). Columns of fewer than 3 pixels are left out; 0
    when none is left."""
    order = np.lexsort((rr, cc))
    rr, cc = rr[order], cc[order]
    start = np.r_[0, np.nonzero(np.diff(cc))[0] + 1]
    stop = np.r_[start[1:], cc.size]
    keep = stop - start >= 3
    if not keep.any():
        return 0.0
    top, bot = start[keep], stop[keep] - 1  # highest row (smallest index) first
    rise = h[rr[top], cc[top]] - h[rr[bot], cc[bot]]
    d = np.hypot(xyz[rr, cc, 0] - camera_c[0], xyz[rr, cc, 1] - camera_c[1])
    run = np.abs(d[top] - d[bot])
    ok = np.isfinite(rise) & np.isfinite(run)
    if not ok.any():
        return 0.0
    return float(np.median(rise[ok] / np.maximum(run[ok], 1e-3)))


def protruding_core(rr: np.ndarray, cc: np.ndarray, h: np.ndarray, xyz: np.ndarray, camera_c: np.ndarray,
                    base_m: float, p: "PlaneFitParams") -> tuple[np.ndarray, np.ndarray]:
    """Return the pixels (rows, cols) of a rock component's most compact protrusion:
    the component itself, or the level set above one of ``core_levels`` heights from
    ``base_m`` (its detection threshold, m) up to ``core_max_fraction`` x its top that
    holds its highest pixel, at most ``core_max_share`` of it, and whose top rises
    above that level at least ``core_gain`` x more steeply, for its width across the
    line of sight, than the best lower choice — grown back by 1 px inside the
    component. ``h`` is the height map (m) and ``xyz`` the points (m) of the image.

    A rock standing on a gentle swell of soil that the ground model does not follow
    (or on soil lifted by correlated stereo noise) makes one raised component whose
    width is the swell's; above the swell's level only the rock remains, as wide as
    itself and nearly as high. A rock alone is most compact from its base (the rise
    of a dome or a block above a level falls faster than its width), so it stays whole.
    """
    hv = h[rr, cc]
    top = float(np.percentile(hv, 95))
    levels = np.linspace(base_m, p.core_max_fraction * top, p.core_levels + 1)[1:]
    if p.core_levels <= 0 or levels.size == 0 or levels[-1] <= base_m:
        return rr, cc
    r0, c0 = int(rr.min()), int(cc.min())
    box = np.full((int(rr.max()) - r0 + 1, int(cc.max()) - c0 + 1), -np.inf)
    box[rr - r0, cc - c0] = hv
    comp = np.isfinite(box)
    peak = np.unravel_index(int(np.argmax(box)), box.shape)
    crop = np.ascontiguousarray(xyz[r0:r0 + box.shape[0], c0:c0 + box.shape[1]], dtype=np.float64)
    cx, cy = float(camera_c[0]), float(camera_c[1])

    def steepness(mask: np.ndarray, level: float) -> float:
        return _steepness(box, mask, crop, cx, cy, level)

    best, core = steepness(comp, 0.0), None
    for level in levels:
        lab, _ = ndi.label(comp & (box > level), structure=np.ones((3, 3)))
        m = lab == lab[peak]
        if lab[peak] == 0 or m.sum() < p.min_component_px:
            break
        s = steepness(m, float(level))
        if s > p.core_gain * best and m.sum() <= p.core_max_share * comp.sum():
            best, core = s, m
    if core is None:
        return rr, cc
    yy, xx = np.nonzero(ndi.binary_dilation(core, mask=comp))
    return yy + r0, xx + c0


@nb.njit(cache=True)
def _steepness(box, mask, xyz, cx, cy, level):
    """(95th percentile of ``box`` over ``mask`` - ``level``) / the mask's width across
    the line of sight (m, at least 1 mm); -inf with fewer than 5 valid points."""
    h, w = mask.shape
    n = 0
    for i in range(h):
        for j in range(w):
            if mask[i, j]:
                n += 1
    hv = np.empty(n)
    xy = np.empty((n, 2))
    k = m = 0
    for i in range(h):
        for j in range(w):
            if mask[i, j]:
                hv[k] = box[i, j]
                k += 1
                if np.isfinite(xyz[i, j, 0]) and np.isfinite(xyz[i, j, 1]) and np.isfinite(xyz[i, j, 2]):
                    xy[m, 0] = xyz[i, j, 0]
                    xy[m, 1] = xyz[i, j, 1]
                    m += 1
    if m < 5:
        return -np.inf
    return (np.percentile(hv, 95.0) - level) / max(_extent_across(xy[:m], cx, cy), 1e-3)


@nb.njit(cache=True)
def _extent_across(xy, cx, cy):
    dx = np.median(xy[:, 0]) - cx
    dy = np.median(xy[:, 1]) - cy
    norm = np.hypot(dx, dy)
    ux, uy = (-dy / norm, dx / norm) if norm > 0 else (1.0, 0.0)
    s = np.sort(xy[:, 0] * ux + xy[:, 1] * uy)
    n = s.size
    return s[int(0.98 * (n - 1) + 0.5)] - s[int(0.02 * (n - 1) + 0.5)]


def _touches(sl: tuple[slice, slice], big: tuple[slice, slice], shape: tuple[int, int]) -> bool:
    """True when a component's box ``sl`` (rectangle coordinates) reaches an edge of the
    rectangle ``big`` that is not an edge of the image."""
    (r, c), (br, bc) = sl, big
    h, w = br.stop - br.start, bc.stop - bc.start
    return ((r.start == 0 and br.start > 0) or (r.stop == h and br.stop < shape[0])
            or (c.start == 0 and bc.start > 0) or (c.stop == w and bc.stop < shape[1]))


def _hysteresis(h, thresh, low, excluded, big, shape, p):
    """Yield (rows, cols) in rectangle coordinates of rock components: seeds above
    ``thresh`` grown into pixels above ``low`` (the rock's base, under the seed
    threshold), unless growing reaches the rectangle's border or more than triples the
    component — then the seed component alone; touching rocks split (``split_touching``)."""
    above = (h > thresh) & ~excluded  # thresholds: scalars or per-pixel arrays
    if np.count_nonzero(above) < p.min_component_px:
        return  # most rectangles: nothing that could make a rock
    lab, n = ndi.label(above, structure=np.ones((3, 3)))
    sizes = np.bincount(lab.ravel())
    if n == 0 or sizes[1:].max() < p.min_component_px:
        return
    low_lab, _ = ndi.label((h > low) & ~excluded, structure=np.ones((3, 3)))
    low_sizes = np.bincount(low_lab.ravel())
    low_boxes = ndi.find_objects(low_lab)
    for c, sl in enumerate(ndi.find_objects(lab), start=1):
        if sl is None or sizes[c] < p.min_component_px or _touches(sl, big, shape):
            continue
        comp = lab[sl] == c
        gid = int(low_lab[sl][comp][0])
        if low_sizes[gid] <= 3 * sizes[c] and not _touches(low_boxes[gid - 1], big, shape):
            sl = low_boxes[gid - 1]
            comp = low_lab[sl] == gid
        prominence = p.split_prominence * (float(np.median(thresh[sl][comp])) if np.ndim(thresh) else thresh)
        parts = (split_touching(comp, h[sl], prominence, p.min_component_px, p.dip_fraction)
                 if p.split_touching else [comp])
        for part in parts:
            rr, cc = np.nonzero(part)
            yield rr + sl[0].start, cc + sl[1].start


def _components(xyz, objs, excluded, camera_c, shape, p, zmap, resolvable):
    """Yield (rectangle, rows, cols, heights) per range-based component of an object;
    fill ``zmap`` / ``resolvable`` with each object's elevation test."""
    for k, sl in enumerate(ndi.find_objects(objs), start=1):
        if sl is None:
            continue
        big = expanded_rect(sl, shape, p.expand)
        sub = xyz[big]
        coef = fit_ground(sub.reshape(-1, 3), p.refits, p.min_points)
        if coef is None:
            continue
        coef, h, sigma = recentred_heights(sub, coef)
        h = h.astype(np.float32)
        own_full = objs[sl] == k
        own_big = objs[big] == k
        oh = h[own_big]
        oh = oh[np.isfinite(oh)]
        ring = h[~own_big]
        ring = ring[np.isfinite(ring)]
        if oh.size >= 3 and ring.size >= 3:
            se = max(sigma, 1e-3) / np.sqrt(max(oh.size / p.corr_px, 1.0))
            pts = xyz[sl][own_full]
            pts = pts[np.isfinite(pts).all(axis=1)]
            span = across_extent(pts, camera_c)
            rise = float(np.mean(oh) - np.median(ring))
            # a rock is a compact protrusion: its mean rise is a fair part of its width
            z = rise / se if rise >= p.min_aspect * span else min(rise / se, 0.0)
            zmap[sl][own_full] = z
            resolvable[sl][own_full] = 0.5 * span > 3 * se
        thresh = max(p.min_height_m, p.noise_sigmas * sigma)
        low = max(0.5 * p.min_height_m, p.low_sigmas * sigma)
        for rr, cc in _hysteresis(h, thresh, low, excluded[big], big, shape, p):
            if own_big[rr, cc].any():
                yield big, rr, cc, h


def _scene_ground(xyz, excluded, camera_c, gm: GroundModel, shape, p):
    """Yield (rectangle, rows, cols, heights) of rock components above the scene's
    metric ground model ``gm`` (the whole image is the rectangle)."""
    h = gm.height_m
    ok = np.isfinite(h)
    if not ok.any():
        return
    noise = np.nan_to_num(gm.noise_m, nan=0.0)
    thresh = np.maximum(p.min_height_m, p.noise_sigmas * noise)
    low = np.maximum(0.5 * p.min_height_m, p.low_sigmas * noise)
    hz = np.where(ok, h, -np.inf)
    full = (slice(0, shape[0]), slice(0, shape[1]))
    for rr, cc in _hysteresis(hz, thresh, low, excluded | ~ok, full, shape, p):
        pts = xyz[rr, cc]
        pts = pts[np.isfinite(pts).all(axis=1)]
        if protrudes(h[rr, cc], pts, camera_c, p.min_top_aspect, p.max_rock_m):  # else a ridge or a swell
            rr, cc = protruding_core(rr, cc, h, xyz, camera_c, float(np.median(thresh[rr, cc])), p)
            yield full, rr, cc, h
        elif (p.cut_min_slope > 0 and rr.min() == 0 and across_extent(pts, camera_c) <= p.max_rock_m
              and front_slope(rr, cc, h, xyz, camera_c) >= p.cut_min_slope):
            yield full, rr, cc, h  # cut by the top border: its top is out of view


def run(state: xr.Dataset, p: PlaneFitParams) -> xr.Dataset:
    """Add ``large_cand`` (int32 labels 1..k of range-based candidates) and ``ground_height_m``
    (float32 height above the local plane in metres where one was fitted, else NaN)."""
    p = scaled(p, state)
    shape = state["segments"].shape
    if "xyz" not in state:
        return state.assign(
            large_cand=(("y", "x"), np.zeros(shape, np.int32)),
            ground_height_m=(("y", "x"), np.full(shape, np.nan, np.float32)),
        )
    xyz = state["xyz"].values
    objs = state["pf_objects"].values.copy()
    if p.fit_small:
        small = state["small_cand"].values
        objs = np.where(small > 0, small + objs.max(), objs).astype(np.int32)
    excluded = state["sky"].values
    height = np.full(shape, np.nan, np.float32)
    zmap = np.full(shape, np.nan, np.float32)
    resolvable = np.zeros(shape, bool)
    cands = []
    fitted = set()
    camera_c = state_attrs.camera_centre(state)
    found = list(_components(xyz, objs, excluded, camera_c, shape, p, zmap, resolvable))
    model = {}
    if p.ground_window_m > 0:
        gm = ground_model(xyz, ~excluded, camera_c, GroundParams(
            window_m=p.ground_window_m, step_m=p.ground_step_m, cell_m=p.ground_cell_m, refits=p.refits,
            min_cells=p.min_points, max_range_m=p.ground_max_range_m, coarse_window_m=p.ground_coarse_window_m,
            max_rise_m=p.ground_max_rise_m))
        found += list(_scene_ground(xyz, excluded, camera_c, gm, shape, p))
        model = {
            "scene_height_m": (("y", "x"), gm.height_m, {"units": "m", "description": "height above the scene ground model"}),
            "scene_noise_m": (("y", "x"), gm.noise_m, {"units": "m", "description": "scene ground model noise"}),
        }
    for big, rr, cc, h in found:
        key = (big[0].start, big[0].stop, big[1].start, big[1].stop)
        if key not in fitted:  # keep the highest estimate where rectangles overlap
            fitted.add(key)
            hv = height[big]
            height[big] = np.where(np.isnan(hv) | (h > hv), h, hv)
        cands.append((rr + big[0].start, cc + big[1].start))
    # largest first; a component mostly covered by kept ones is the same rock again
    cands.sort(key=lambda rc: -rc[0].size)
    large = np.zeros(shape, np.int32)
    n = 0
    for rr, cc in cands:
        taken = large[rr, cc] > 0
        if taken.mean() > p.max_overlap:
            continue
        n += 1
        free = ~taken
        large[rr[free], cc[free]] = n
    order = np.zeros(n + 1, np.int32)
    if n:
        # number in raster order of first pixel for stable ids
        flat = large.ravel()
        ids, first = np.unique(flat, return_index=True)
        ids, first = ids[ids > 0], first[ids > 0]
        order[ids[np.argsort(first)]] = np.arange(1, ids.size + 1, dtype=np.int32)
    large = order[large]
    return state.assign(
        large_cand=(("y", "x"), large, {"description": "range-based rock candidates"}),
        ground_height_m=(("y", "x"), height, {"units": "m", "description": "height above the local ground plane"}),
        object_z=(("y", "x"), zmap, {"description": "object mean height / its standard error"}),
        object_resolvable=(("y", "x"), resolvable, {"description": "range could resolve a rock this size"}),
        **model,
    )


STAGE = Stage(
    name="di-plane-fit",
    slot="rover/plane-fit",
    version="1.18",
    params=PlaneFitParams,
    run=run,
    doc="targeted ground plane fit with refits under the plane; >2 cm (and > 3 sigma noise) above = rock",
    requires=("segments", "sky", "pf_objects"),
    uses=("attrs.pixel_scale", "xyz", "small_cand", "attrs.camera"),
    provides=("large_cand", "object_z", "object_resolvable", "ground_height_m", "scene_height_m", "scene_noise_m")
)
