"""A boulder's limb: the ring of outline pixels the segmentation leaves out (``tof/shape``).

The segmentation works on 3 cm voxels and removes their boundaries, and the flat-face
extension stops where the normals turn, so a boulder's footprint ends about a pixel
inside its outline. On dev drawpoint seed 100 the detections held 86 % of their
boulders' pixels, and four in five of the pixels they missed lay in the ring just
outside them. Where the boulder stands against what lies behind it (its limb), such a
pixel is easy to tell: the surface recedes there, so it lies a little farther than the
boulder pixel beside it, by at most one pixel's footprint times the tangent of the
steepest incidence a surface is seen at (``r x pitch x tan(max incidence)``, the
scatter filter's slope, `tof/scatter.py`), and past it, away from the boulder, the range
jumps by more than that to what is behind (or there is no return; past the frame's
edge nothing is known, and no pixel joins there). A ring pixel joins
the boulder beside it when all three hold. Nothing nearer joins (what is in front of a
boulder: a neighbour, the pile before its foot), nor the pile seen past the limb, nor a
pixel of a surface that goes on past it: where a boulder meets the pile around it, or
a patch found on a wall, the next pixel out continues the same surface. Taking those
too (the whole ring within the slope) measured the dimensions better still, but grew
the false boulders found on walls past the 0.4 m of an oversize boulder
(`docs/quality.md`, *TOF drawpoints*). One ring only: the footprint's shortfall is
about a pixel.
"""

from __future__ import annotations

import numpy as np

from rockcat.plugins.tof.scatter import NEIGHBOURS_8

_SIDE_FIRST = sorted(NEIGHBOURS_8, key=lambda o: abs(o[0]) + abs(o[1]))  # of boulder pixels as near, the side one's direction wins


def outline_ring(label: np.ndarray, range_img: np.ndarray, free: np.ndarray, slope_per_m: float) -> np.ndarray:
    """Return the (height, width) boulder labels (0: none) with each boulder's limb
    pixels added (see the module docstring).

    ``label``: boulder labels per pixel; ``range_img``: range (m, NaN without a return);
    ``free``: pixels a boulder may take (a return that is no other boulder's, no dirt,
    not the rock around the pile); ``slope_per_m``: the largest range step between
    neighbouring pixels on one surface, per metre of range (pitch x tan(max incidence)).
    A pixel beside two boulders joins neither."""
    h, w = label.shape
    pad_l = np.pad(label, 2)
    pad_r = np.pad(range_img, 2, constant_values=-np.inf)  # past the frame's edge: unknown, no jump
    nearest = np.full((h, w), np.inf)  # the nearest boulder pixel's range among the 8 neighbours
    beyond = np.full((h, w), np.nan)  # the range of the pixel past this one, away from that boulder pixel
    owner = np.zeros((h, w), label.dtype)
    clash = np.zeros((h, w), bool)
    for dy, dx in _SIDE_FIRST:
        nl = pad_l[2 + dy:2 + dy + h, 2 + dx:2 + dx + w]
        nr = pad_r[2 + dy:2 + dy + h, 2 + dx:2 + dx + w]  # a boulder pixel is always inside the frame
        on = nl > 0
        clash |= on & (owner > 0) & (nl != owner)
        owner = np.where(on & (owner == 0), nl, owner)
        closer = on & (nr < nearest)
        nearest = np.where(closer, nr, nearest)
        beyond = np.where(closer, pad_r[2 - dy:2 - dy + h, 2 - dx:2 - dx + w], beyond)
    step = range_img - nearest
    with np.errstate(invalid="ignore"):
        receding = (step >= 0) & (step < nearest * slope_per_m)
        jump_past = ~(beyond - range_img <= range_img * slope_per_m)  # NaN (no return) counts as a jump
        join = (label == 0) & free & (owner > 0) & ~clash & receding & jump_past
    return np.where(join, owner, label)
