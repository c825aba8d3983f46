"""Returns from no surface: dust, spray, flying pixels, found on the pixel grid.

A time-of-flight pixel that sees a surface has neighbours on the same surface: the
ranges of adjacent pixels differ by the surface's slope across one pixel's angle,
``r x pitch x tan(incidence)``, plus range noise. A pixel that sees a cloud of dust or
spray returns from a scatterer at a random depth inside the cloud, and its neighbours
from other depths or from the rock behind; a flying pixel at a depth edge lies between
two surfaces. So a return is kept as a surface return when at least
``min_neighbours`` of its 8 neighbours lie within

    tolerance(r) = r x (pitch x tan(max_incidence_deg) + 3 x sqrt(2) x noise)

of its range, where ``pitch`` is the angle between neighbouring rays (measured on the
frame) and ``noise`` the frame's relative range noise (range noise over range: TOF
noise grows with range, as the amplitude falls with its square). ``noise`` is read off
the frame itself: the second difference of the range along each row is
``sqrt(6) x sigma`` on a surface, so ``1.4826 x median(|second difference| / r) /
sqrt(6)``. A dense cloud puts a scatterer in most triples of adjacent pixels and
inflates that median (30-fold on a drawpoint frame with a quarter of it in dust), so
the noise is read again over the triples found on a surface, and the test repeated. A
surface seen at up to ``max_incidence_deg`` (80: a wall along the line of sight) keeps
its neighbours; a boulder's outline keeps those on its side.

``min_neighbours`` is 1 by default: a lone return goes (90 % of a dust cloud's returns
when up to a quarter of the rays through its core stop in it, 75 % when six in ten
do), a flying pixel that agrees with one other along its depth edge stays. Three drop nearly every dust
return, and the flying pixels along boulders' outlines with them; the protrusion test's
ring reads those (``tof/classify``), and on the fragment pile three lost 3 of its 42
boulders (``docs/quality.md``, *TOF drawpoints*).

Only organized frames have a pixel grid; an unorganized cloud is passed through.
"""

from __future__ import annotations

import numpy as np

from rockcat.plugins.tof.pixel_grid import pixel_pitch_rad, range_image

_PASSES = 3  # noise read, surface found, noise read again on the surface only: a dense cloud inflates the first
NEIGHBOURS_8 = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]  # (row, column) offsets
MAX_INCIDENCE_DEG = 80.0  # the steepest incidence a surface is taken to keep its returns at (deg): a wall along the line of sight

def relative_noise(rng_img: np.ndarray, surface: np.ndarray | None = None) -> float:
    """Return the frame's range noise over range (dimensionless), read robustly off the
    second differences of the range along its rows, over the triples of adjacent pixels
    that all lie in ``surface`` (default: every return); 0 when there are none."""
    img = rng_img if surface is None else np.where(surface, rng_img, np.nan)
    mid = img[:, 1:-1]
    d2 = (img[:, :-2] + img[:, 2:] - 2 * mid) / mid
    d2 = np.abs(d2[np.isfinite(d2)])
    return float(1.4826 * np.median(d2) / np.sqrt(6.0)) if d2.size else 0.0


def surface_returns(xyz: np.ndarray, raw: np.ndarray, width: int, height: int, max_incidence_deg: float = MAX_INCIDENCE_DEG,
                    min_neighbours: int = 1, pitch_rad: float | None = None) -> tuple[np.ndarray, dict[str, float]]:
    """Return (mask over the points: True for a surface return, and the figures used:
    ``pitch_rad``, ``noise_rel``, ``tolerance_per_m``). ``pitch_rad``: the angle between
    neighbouring rays when already measured (``pixel_pitch_rad``). An unorganized frame
    (``height`` 1) keeps every point."""
    pitch = pixel_pitch_rad(xyz, raw, width, height) if pitch_rad is None else pitch_rad
    if height <= 1 or pitch == 0.0:
        return np.ones(len(xyz), bool), {"pitch_rad": 0.0, "noise_rel": 0.0, "tolerance_per_m": 0.0}
    img = range_image(xyz, raw, width, height)
    pad = np.pad(img, 1, constant_values=np.nan)
    slope = pitch * np.tan(np.radians(max_incidence_deg))
    surface = None
    for _ in range(_PASSES):
        noise = relative_noise(img, surface)
        per_m = slope + 3.0 * np.sqrt(2.0) * noise
        agree = np.zeros((height, width), np.int8)
        for dy, dx in NEIGHBOURS_8:
            nb = pad[1 + dy:1 + dy + height, 1 + dx:1 + dx + width]
            agree += np.abs(nb - img) <= img * per_m  # NaN compares False: no return, no agreement
        surface = agree >= min_neighbours
    keep = surface.ravel()[raw]
    return keep, {"pitch_rad": pitch, "noise_rel": noise, "tolerance_per_m": float(per_m)}
