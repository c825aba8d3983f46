"""The frame's border, which the protrusion test needs to know where a candidate's
ring was cut by the field of view: the outer pixels of an organized frame, and the
same points of an unorganized one from their view directions alone."""

import numpy as np
import xarray as xr

from rockcat.plugins.tof.frame_border import frame_border, view_border
from rockcat.synth.tof import render_frame


def test_frame_border_marks_the_coarse_points_on_the_frame_edge():
    width, height = 6, 5
    raw = np.arange(width * height)
    state = xr.Dataset({"raw_index": (("point",), raw), "coarse_of_point": (("point",), raw.copy()),
                        "cxyz": (("coarse", "xyz"), np.zeros((len(raw), 3)))}, attrs={"width": width, "height": height})
    border = frame_border(state, margin_px=0).reshape(height, width)
    assert border[0].all() and border[-1].all() and border[:, 0].all() and border[:, -1].all()
    assert not border[1:-1, 1:-1].any()


def _pixel_border(h: int, w: int, margin: int = 1) -> np.ndarray:
    r, c = np.mgrid[0:h, 0:w]
    return (r <= margin) | (r >= h - 1 - margin) | (c <= margin) | (c >= w - 1 - margin)


def test_an_unorganized_frame_finds_the_organized_frames_border():
    frame = render_frame(3)
    h, w = frame.xyz.shape[:2]
    valid = np.isfinite(frame.xyz).all(axis=-1)
    pts = frame.xyz[valid].astype(np.float64)
    expected = _pixel_border(h, w)[valid]
    got = view_border(pts)
    assert expected.sum() > 500
    assert (got == expected).mean() > 0.999
    # the same through the stage's state: unorganized (height 1), no raw pixel grid
    state = xr.Dataset({"xyz": (("point", "xyz"), pts), "coarse_of_point": (("point",), np.arange(len(pts))),
                        "raw_index": (("point",), np.arange(len(pts))), "cxyz": (("coarse", "xyz"), pts)},
                       attrs={"width": len(pts), "height": 1})
    assert np.array_equal(frame_border(state), got)
    # an OpenGL-style frame (looking along -z) has the same border
    assert np.array_equal(view_border(pts * np.array([1.0, -1.0, -1.0])), got)


def test_returns_reaching_the_top_only_at_a_crest_make_no_border():
    frame = render_frame(3)
    h, w = frame.xyz.shape[:2]
    r, c = np.mgrid[0:h, 0:w]
    crest = r >= 20 + (0.004 * (c - w / 2) ** 2).astype(int)  # sky above a rounded pile top
    valid = np.isfinite(frame.xyz).all(axis=-1) & crest
    got = view_border(frame.xyz[valid].astype(np.float64))
    rows, cols = r[valid], c[valid]
    top = rows <= rows.min() + 1
    assert not got[top & (cols > 2) & (cols < w - 3)].any()  # the crest's top is no border
    assert got[rows >= h - 2].all() and got[(cols <= 1) | (cols >= w - 2)].all()  # bottom and sides are
