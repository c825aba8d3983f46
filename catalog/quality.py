"""A physical-sense check of each rover rock's measurements before it is catalogued.

A rock's metric width must agree with its pixel footprint at its range: through the
camera model, a pixel at range r spans about r / f metres (f the focal length in
pixels, ``CAHV.pointing()["hs"]``), so a footprint w pixels wide at range r is about
w r / f metres wide. Stereo noise, partial ranges and obliquity move the two apart by
tens of per cent (median measured width / footprint width 0.87 on the synthetic demo,
1st percentile 0.47); a factor of ``max_size_ratio`` either way is a contradiction (the
demo's 0.18 mm-wide "rock" one pixel wide at 1.8 m: 0.12). A footprint narrower than
``min_footprint_px`` in either direction cannot be measured at all.

``quality`` is ``ok``, or the names of the failed checks joined by ``,``; null where no
check applies (image-only rocks, TOF boulders, scenes without a camera model).
Size-frequency work leaves flagged rocks out by default (``rockcat sfd --all-rocks``
keeps them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rockcat import state_attrs

OK = "ok"


@dataclass(frozen=True)
class QualityParams:
    """Limits of the check."""

    max_size_ratio: float = 4.0  # measured width vs footprint width at the range, either way
    min_footprint_px: int = 2  # narrowest measurable footprint (px, rows and columns)


def pixel_scale(range_m: np.ndarray, focal_px: float) -> np.ndarray:
    """Return the metres one pixel spans at each range (m/px): range / focal length."""
    return np.asarray(range_m, float) / float(focal_px)


def focal_px(attrs) -> float | None:
    """Return the horizontal focal length (px) of the state's camera model, or None."""
    model = state_attrs.camera(attrs)
    return model.pointing()["hs"] if model is not None else None


def check(range_m, width_m, width_px, height_px, focal: float,
          params: QualityParams = QualityParams()) -> tuple[list[str | None], np.ndarray]:
    """Return each rock's quality (``ok``, the failed checks joined by ``,``, or None
    where it has no metric width or range) and its pixel scale (m/px, NaN without a
    range), from its range (m), measured width (m), footprint width and height (px) and
    the camera's focal length (px)."""
    r = np.asarray(range_m, float)
    w = np.asarray(width_m, float)
    wpx = np.asarray(width_px, float)
    hpx = np.asarray(height_px, float)
    scale = pixel_scale(r, focal)
    expected = wpx * scale
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = w / expected
    out: list[str | None] = []
    for i in range(r.size):
        if not (np.isfinite(r[i]) and np.isfinite(w[i])):
            out.append(None)
            continue
        failed = []
        if min(wpx[i], hpx[i]) < params.min_footprint_px:
            failed.append("footprint_too_thin")
        if not (1 / params.max_size_ratio <= ratio[i] <= params.max_size_ratio):
            failed.append("size_vs_footprint")
        out.append(",".join(failed) or OK)
    return out, scale
