"""``rover/classify``: sky, background, small objects, shadows (Di et al. sec. 2.2).

Rules of the paper: the largest region is background; objects under 800 px are
small, the rest large; a small object with 8-bit mean < 40 and std < 15 is a shadow;
small non-shadow objects are small-rock candidates; large objects and shadows go to
the targeted plane fit.

Beyond the paper:

* **Sky** is found first and excluded, so that neither sky nor "background = sky"
  ever happens. A region is sky when it is connected to the top edge through sky
  regions, is smooth (mean 5x5 local std under max(``sky_max_texture``, ``sky_texture_ratio`` x
  the median local std of the scene's ground, i.e. of pixels 5 deg below the horizon) —
  the 8-bit stretch scales sensor noise differently per image), is not darker
  than the ground background, and — when known — lies above ``sky_min_elevation_deg``
  (camera model in the local-level frame) and has no XYZ (null fraction above
  ``sky_min_null_fraction``). Rocks that matter lie well below the horizon: at 30 m
  a camera 1.5 m up sees the ground at -2.9 deg.
* **Image-only filter** (scenes without XYZ, ``image_only_filter``): literal rules
  call nearly every non-background segment a rock. Candidates are kept only when
  they stand out from the surrounding ground — contrast between the segment and a
  ring around it above ``min_contrast`` ring standard deviations — or touch a shadow
  segment on their anti-sun side; adjacent kept pieces are joined into one rock.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np
import xarray as xr
from scipy import ndimage as ndi

from rockcat.camera import CAHV, elevation_map
from rockcat.plugin import Stage
from rockcat.plugins.rover.regions import adjacency, local_std, region_stats, relabel_sequential


@dataclass(frozen=True)
class ClassifyParams:
    """Object classification thresholds (Di et al. defaults; sky and image-only rules ours)."""

    small_max_px: int = field(default=800, metadata={"help": "objects under this area are small (px)"})
    shadow_max_mean: float = field(default=40.0, metadata={"help": "shadow: 8-bit mean below this"})
    shadow_max_std: float = field(default=15.0, metadata={"help": "shadow: 8-bit std below this"})
    detect_sky: bool = field(default=True, metadata={"help": "find and exclude sky"})
    sky_max_texture: float = field(default=4.0, metadata={"help": "sky: mean 5x5 local std below this (8-bit)"})
    sky_texture_ratio: float = field(default=0.85, metadata={"help": "sky: or below this x the ground's median local std"})
    sky_min_elevation_deg: float = field(default=-3.0, metadata={"help": "sky: median ray elevation above (deg)"})
    sky_min_null_fraction: float = field(default=0.9, metadata={"help": "sky: XYZ null fraction above"})
    image_only_filter: bool = field(default=True, metadata={"help": "reject soil texture when there is no XYZ"})
    min_contrast: float = field(default=1.5, metadata={"help": "image-only: |mean - ring mean| / ring std"})
    ring_px: int = field(default=6, metadata={"help": "image-only: width of the surrounding ring (px)"})


def _sky(state: xr.Dataset, seg: np.ndarray, n: int, img8: np.ndarray, p: ClassifyParams) -> np.ndarray:
    """Return a boolean per-region array: True for sky regions."""
    cnt, mean, _ = region_stats(seg, img8, n)
    lstd = local_std(img8)
    _, texture, _ = region_stats(seg, lstd, n)
    below = np.ones(seg.shape, bool)
    elev = None
    if "camera" in state.attrs:
        cam = CAHV.from_dict(json.loads(state.attrs["camera"]))
        level = np.asarray(json.loads(state.attrs["to_level"])) if "to_level" in state.attrs else None
        elev = elevation_map(cam, seg.shape, level)
        below = elev < p.sky_min_elevation_deg - 5.0  # clearly ground
    # smooth relative to this scene's own ground (the 8-bit stretch scales the noise)
    ground_tex = float(np.median(lstd[below])) if below.any() else 0.0
    ok = texture < max(p.sky_max_texture, p.sky_texture_ratio * ground_tex)
    if elev is not None:
        # the mean elevation per region is enough here (a median would need sorting)
        _, mean_elev, _ = region_stats(seg, elev, n)
        ok &= mean_elev > p.sky_min_elevation_deg
    if "xyz" in state:
        null = ~np.isfinite(state["xyz"].values[..., 2])
        _, null_frac, _ = region_stats(seg, null.astype(np.float32), n)
        ok &= null_frac > p.sky_min_null_fraction
    # grow from the top edge through qualifying, adjacent regions
    a, b = adjacency(seg)
    sky = np.zeros(n, bool)
    frontier = [int(r) for r in np.unique(seg[0]) if ok[r]]
    sky[frontier] = True
    nbrs: dict[int, list[int]] = {}
    for i, j in zip(a.tolist(), b.tolist()):
        nbrs.setdefault(i, []).append(j)
        nbrs.setdefault(j, []).append(i)
    while frontier:
        r = frontier.pop()
        for q in nbrs.get(r, ()):
            if not sky[q] and ok[q]:
                sky[q] = True
                frontier.append(q)
    if sky.any():
        # sky is not darker than the ground it hangs over
        ground = ~sky
        ground_mean = np.average(mean[ground], weights=cnt[ground]) if ground.any() else 0.0
        sky_mean = np.average(mean[sky], weights=cnt[sky])
        if sky_mean < ground_mean:
            sky[:] = False
    return sky


def _contrast_keep(seg: np.ndarray, cand: np.ndarray, bg: np.ndarray, img8: np.ndarray, p: ClassifyParams) -> np.ndarray:
    """Return a per-region bool: candidate stands out from its surrounding ring."""
    n = cand.size
    keep = np.zeros(n, bool)
    objs = ndi.find_objects(seg + 1)
    f = img8.astype(np.float64)
    for r in np.flatnonzero(cand):
        sl = objs[r]
        if sl is None:
            continue
        r0, r1 = max(sl[0].start - p.ring_px, 0), min(sl[0].stop + p.ring_px, seg.shape[0])
        c0, c1 = max(sl[1].start - p.ring_px, 0), min(sl[1].stop + p.ring_px, seg.shape[1])
        sub = seg[r0:r1, c0:c1]
        inside = sub == r
        ring = ndi.binary_dilation(inside, iterations=p.ring_px) & ~inside & bg[r0:r1, c0:c1]
        if ring.sum() < 10:
            continue
        vals = f[r0:r1, c0:c1]
        ring_v = vals[ring]
        contrast = abs(vals[inside].mean() - ring_v.mean()) / max(ring_v.std(), 2.0)
        keep[r] = contrast > p.min_contrast
    return keep


def run(state: xr.Dataset, p: ClassifyParams) -> xr.Dataset:
    """Add ``sky`` (bool), ``shadow`` (bool), ``small_cand`` (int32 labels 1..k, 0 none)
    and ``pf_objects`` (int32 labels of large objects and shadows for the plane fit)."""
    seg = state["segments"].values
    img8 = state["image8"].values
    n = int(seg.max()) + 1
    sky_r = _sky(state, seg, n, img8, p) if p.detect_sky else np.zeros(n, bool)
    valid = np.isfinite(state["image_dn"].values)
    _, invalid_frac, _ = region_stats(seg, (~valid).astype(np.float32), n)
    excluded = sky_r | (invalid_frac > 0.5)
    cnt, mean, std = region_stats(seg, img8, n)
    area = np.where(excluded, -1, cnt)
    background = int(np.argmax(area))
    obj = ~excluded
    obj[background] = False
    small = obj & (cnt < p.small_max_px)
    shadow = small & (mean < p.shadow_max_mean) & (std < p.shadow_max_std)
    cand = small & ~shadow
    large = obj & ~small
    image_only = "xyz" not in state
    bg_mask = seg == background
    keep = _contrast_keep(seg, cand, bg_mask, img8, p)
    if image_only and p.image_only_filter:
        a, b = adjacency(seg)
        touches_shadow = np.zeros(n, bool)
        m = shadow[a] & cand[b]
        touches_shadow[b[m]] = True
        m = shadow[b] & cand[a]
        touches_shadow[a[m]] = True
        cand = cand & (keep | touches_shadow)
        # large objects become candidates too when they stand out (no plane fit possible)
        cand |= large & _contrast_keep(seg, large, bg_mask, img8, p)
    cand_mask = cand[seg]
    if image_only and p.image_only_filter:
        small_lab, _ = ndi.label(cand_mask, structure=np.ones((3, 3)))  # join adjacent pieces
    else:
        small_lab = np.where(cand_mask, seg + 1, 0)
    pf = (large | shadow)[seg]
    return state.assign(
        sky=(("y", "x"), sky_r[seg], {"description": "sky (excluded)"}),
        shadow=(("y", "x"), shadow[seg], {"description": "shadow objects"}),
        contrast_ok=(("y", "x"), (keep & cand)[seg], {"description": "candidate stands out from its ring"}),
        small_cand=(("y", "x"), relabel_sequential(small_lab.astype(np.int32)), {"description": "small-rock candidates"}),
        pf_objects=(("y", "x"), relabel_sequential(np.where(pf, seg + 1, 0).astype(np.int32)),
                    {"description": "large objects and shadows for the plane fit"}),
    ).assign_attrs(background_region=background)


STAGE = Stage(
    name="di-classify",
    slot="rover/classify",
    version="1.1",
    params=ClassifyParams,
    run=run,
    doc="background, small objects, shadows (Di et al.); sky exclusion and image-only filter",
)
