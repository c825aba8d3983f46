"""A rock the image outlines where stereo has no range is measured through the
camera model on the ground next to it (``rover/margin.py``; merge method ``margin``)."""

import json

import numpy as np
import pytest
import xarray as xr

from rockcat.camera import CAHV
from rockcat.plugins.rover import merge, shape
from rockcat.plugins.rover.margin import silhouette_points

CAM = CAHV.looking(np.array([0.0, 0.0, -1.5]), azimuth_deg=0.0, elevation_deg=-25.0, focal_px=300.0,
                   width=256, height=256)


def _render(centre: np.ndarray, radius: float, slope_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Ray-cast a ground plane rising ``slope_deg`` along +X (Z down) with a
    hemisphere of ``radius`` (m) sitting on it at ``centre``. Returns (xyz (256, 256, 3)
    in metres, rock mask)."""
    rows, cols = np.mgrid[0:256, 0:256]
    d = CAM.rays(rows, cols)
    c = np.asarray(CAM.c)
    a = -np.tan(np.radians(slope_deg))  # Z = a X: rising ground ahead
    t_ground = (a * c[0] - c[2]) / (d[..., 2] - a * d[..., 0])
    oc = c - centre
    b = (d * oc).sum(-1)
    disc = b * b - (oc @ oc - radius * radius)
    t_rock = np.where(disc > 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
    hit = c + np.where(np.isfinite(t_rock), t_rock, 0.0)[..., None] * d
    up = np.array([a, 0.0, -1.0]) / np.hypot(a, 1.0)  # the ground's upward normal
    rock = np.isfinite(t_rock) & ((hit - centre) @ up >= 0) & (t_rock < t_ground)
    t = np.where(rock, t_rock, t_ground)
    return c + t[..., None] * d, rock


@pytest.mark.parametrize("slope_deg", [0.0, 15.0])
def test_a_hemisphere_cast_on_its_ground_has_its_width_height_and_range(slope_deg):
    radius, x = 0.12, 4.0
    z = -np.tan(np.radians(slope_deg)) * x
    centre = np.array([x, -0.8, z])
    _, rock = _render(centre, radius, slope_deg)
    rr, cc = np.nonzero(rock)
    plane = np.array([-np.tan(np.radians(slope_deg)), 0.0, 0.0])
    pts = silhouette_points(rr, cc, CAM, plane)
    assert np.isfinite(pts).all()
    across = pts[:, 1]
    width = np.percentile(across, 99.5) - np.percentile(across, 0.5)  # as the shape stage
    up = np.array([plane[0], plane[1], -1.0]) / np.linalg.norm([plane[0], plane[1], -1.0])
    heights = (pts - np.array([0.0, 0.0, 0.0])) @ up
    assert width == pytest.approx(2 * radius, rel=0.1)
    # a sphere's top outline seen from theta above cast at its centre's distance: r / cos(theta)
    assert np.percentile(heights, 98) == pytest.approx(radius, rel=0.15)
    rng = np.linalg.norm(np.median(pts, axis=0) - np.asarray(CAM.c))
    assert rng == pytest.approx(np.linalg.norm(centre - np.asarray(CAM.c)), rel=0.05)


def test_merge_and_shape_measure_an_image_rock_without_xyz():
    centre = np.array([4.0, -0.8, 0.0])
    xyz, rock = _render(centre, 0.12)
    assert rock[:, :80].sum() == rock.sum()  # wholly in the margin below
    xyz = xyz.copy()
    xyz[:, :80] = np.nan  # the left eye's first columns: no stereo match
    shape_ = rock.shape
    labels = rock.astype(np.int32)
    state = xr.Dataset(
        {
            "xyz": (("y", "x", "xyz"), xyz.astype(np.float32)),
            "large_cand": (("y", "x"), np.zeros(shape_, np.int32)),
            "small_cand": (("y", "x"), labels),
            "shadow": (("y", "x"), np.zeros(shape_, bool)),
            "object_z": (("y", "x"), np.full(shape_, np.nan, np.float32)),
            "object_resolvable": (("y", "x"), np.zeros(shape_, bool)),
            "contrast_ok": (("y", "x"), rock),
            "segments": (("y", "x"), labels + 1),
            "sky": (("y", "x"), np.zeros(shape_, bool)),
        },
        attrs={"camera": json.dumps(CAM.to_dict())},
    )
    out = shape.run(merge.run(state, merge.MergeParams()), shape.ShapeParams())
    assert list(out["method"].values) == ["margin"]
    assert float(out["width_m"][0]) == pytest.approx(0.24, rel=0.1)
    assert float(out["height_m"][0]) == pytest.approx(0.12, rel=0.15)
    assert float(out["range_m"][0]) == pytest.approx(np.linalg.norm(centre - np.asarray(CAM.c)), rel=0.05)
    # the same rock with its XYZ is measured from its points (method small)
    state["xyz"] = (("y", "x", "xyz"), _render(centre, 0.12)[0].astype(np.float32))
    assert list(merge.run(state, merge.MergeParams())["method"].values) == ["small"]


def test_no_ground_near_means_no_margin_rock():
    centre = np.array([4.0, -0.8, 0.0])
    xyz, rock = _render(centre, 0.12)
    labels = rock.astype(np.int32)
    state = xr.Dataset(
        {
            "xyz": (("y", "x", "xyz"), np.full(xyz.shape, np.nan, np.float32)),  # no XYZ at all
            "large_cand": (("y", "x"), np.zeros(rock.shape, np.int32)),
            "small_cand": (("y", "x"), labels),
            "shadow": (("y", "x"), np.zeros(rock.shape, bool)),
            "object_z": (("y", "x"), np.full(rock.shape, np.nan, np.float32)),
            "object_resolvable": (("y", "x"), np.zeros(rock.shape, bool)),
            "contrast_ok": (("y", "x"), rock),
        },
        attrs={"camera": json.dumps(CAM.to_dict())},
    )
    assert merge.run(state, merge.MergeParams())["rocks"].values.max() == 0
