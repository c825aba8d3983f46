"""Image-only path: soil texture is rejected, pieces of one rock are joined, touching rocks stay apart.

The scene is built from physics, not from the synthetic renderer: a soil with a
smooth albedo ramp, waves and noise; rocks are Lambertian spheres lit from the
upper left (ambient skylight on the unlit side), each casting a shadow onto the
soil on its anti-sun side; two of them touch, the nearer one hiding the edge of
the other. (A rock hidden so far that its outline turns concave fails the
solidity test: a known limit of the image-only path.)
"""

import numpy as np
import xarray as xr

from rockcat.plugins.rover import classify, segment


def _scene():
    rng = np.random.default_rng(3)
    h, w = 220, 320
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    img = 95 + 0.12 * xx + 10 * np.sin(yy / 23.0) + rng.normal(0, 2.0, (h, w))  # soil ramp and waves
    rocks = []

    sun = np.array([-0.6, -0.3, 0.74])  # (x, y, towards the camera), unit length

    def rock(cy, cx, r, albedo, in_front_of=None):
        d = np.hypot(yy - cy, xx - cx)
        shadow = (np.hypot(yy - cy, xx - cx - 0.5 * r) < r) & (d >= r)  # cast away from the sun
        free = ~np.logical_or.reduce(rocks) if rocks else np.ones_like(shadow)
        img[shadow & free] = 30 + rng.normal(0, 2.0, (shadow & free).sum())
        disc = d < r
        nz = np.sqrt(np.clip(1 - (d / r) ** 2, 0, 1))
        shade = np.clip(((xx - cx) / r * sun[0] + (yy - cy) / r * sun[1] + nz * sun[2]), 0, 1)
        img[disc] = (45 + albedo * shade + rng.normal(0, 3.0, (h, w)))[disc]
        for other in rocks:
            other &= ~disc  # this rock is nearer: it hides what it covers
        rocks.append(disc)

    rock(60, 70, 24, 170)  # a lone rock: lit and unlit sides, soft terminator
    rock(150, 244, 20, 150)  # a rock touching the next, nearer one
    rock(150, 205, 22, 190)
    state = xr.Dataset({"image_dn": (("y", "x"), np.clip(img, 0, 255).astype(np.float32))})
    state = segment.run(state, segment.SegmentParams())
    # no sky in this view (its smooth soil would pass the sky texture test)
    return classify.run(state, classify.ClassifyParams(detect_sky=False, image_method="grouping")), rocks


def _iou(a, b):
    return (a & b).sum() / (a | b).sum()


def test_each_rock_is_one_candidate_and_soil_is_none():
    st, rocks = _scene()
    lab = st["small_cand"].values
    all_rocks = np.logical_or.reduce(rocks)
    # soil (the ramp, the waves, the noise) is not a rock: few candidate pixels off the rocks,
    # which are shadow joined with a rock's unlit side
    off_rock = (lab > 0) & ~all_rocks
    assert off_rock.sum() < 0.35 * all_rocks.sum()
    for disc in rocks:
        ids, counts = np.unique(lab[disc], return_counts=True)
        best = ids[np.argmax(np.where(ids > 0, counts, 0))]
        assert best > 0, "rock not found"
        assert _iou(lab == best, disc) >= 0.5, "rock not covered by one candidate"


def test_touching_rocks_stay_two():
    st, rocks = _scene()
    lab = st["small_cand"].values
    a = np.bincount(lab[rocks[1]]).argmax()
    b = np.bincount(lab[rocks[2]]).argmax()
    assert a > 0 and b > 0 and a != b
