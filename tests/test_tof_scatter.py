"""Returns from no surface (tof/scatter.py): a dust cloud in front of a surface is
dropped, the surface is kept, even seen at a grazing angle or behind the cloud."""

import numpy as np
import pytest

from rockcat.plugins.tof.scatter import relative_noise, surface_returns
from rockcat.synth.tof import HEIGHT, WIDTH, pixel_rays

RAYS = pixel_rays(WIDTH, HEIGHT).reshape(-1, 3)


def _plane(distance: float, tilt_deg: float, noise_rel: float = 0.002, seed: int = 0) -> np.ndarray:
    """Return each pixel's range (m) to a plane ``distance`` ahead, turned ``tilt_deg``
    about the vertical axis (incidence ``tilt_deg`` at the centre), with range noise
    ``noise_rel`` x range."""
    n = np.array([np.sin(np.radians(tilt_deg)), 0.0, -np.cos(np.radians(tilt_deg))])
    r = distance * np.cos(np.radians(tilt_deg)) / np.abs(RAYS @ n)
    return r * (1 + noise_rel * np.random.default_rng(seed).normal(size=r.shape))


def _dust(r: np.ndarray, share: float, at_m: float = 1.5, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Return (ranges with ``share`` of the rays stopped by dust at ``at_m`` +- 0.25 m
    in a disc at the frame's centre, the dust mask)."""
    rng = np.random.default_rng(seed)
    yy, xx = np.divmod(np.arange(r.size), WIDTH)
    disc = (yy - HEIGHT / 2) ** 2 + (xx - WIDTH / 2) ** 2 < (0.35 * WIDTH) ** 2
    dust = disc & (rng.random(r.size) < share / disc.mean())
    return np.where(dust, at_m + 0.25 * rng.normal(size=r.size), r), dust


def _keep(r: np.ndarray, min_neighbours: int = 1) -> tuple[np.ndarray, dict]:
    return surface_returns(RAYS * r[:, None], np.arange(r.size), WIDTH, HEIGHT, min_neighbours=min_neighbours)


@pytest.mark.parametrize("tilt", [0.0, 45.0, 60.0])
def test_a_surface_keeps_its_returns_even_at_a_grazing_angle(tilt):
    """At 60 degrees at the centre the frame's edge sees the plane at 82 degrees."""
    keep, fig = _keep(_plane(5.0, tilt))
    assert keep.mean() > 0.99
    assert fig["noise_rel"] == pytest.approx(0.002, rel=0.3)  # read off the frame


@pytest.mark.parametrize("min_neighbours, dust_kept, rock_kept", [(1, 0.25, 0.99), (3, 0.02, 0.98)])
def test_a_dust_cloud_is_dropped_and_the_rock_behind_it_kept(min_neighbours, dust_kept, rock_kept):
    """A cloud over a tenth of the frame, a quarter of the rays through it stopped: one
    neighbour on the same surface (the default) drops all but the dust returns that
    happen to lie beside another at the same depth, three drop nearly all."""
    r, dust = _dust(_plane(5.0, 30.0), share=0.1)
    keep, _ = _keep(r, min_neighbours)
    assert keep[dust].mean() < dust_kept
    assert keep[~dust].mean() > rock_kept


def test_a_dense_cloud_does_not_inflate_the_noise_it_is_judged_by():
    """A quarter of the frame in dust puts a scatterer in most triples of adjacent pixels:
    the noise read over every return is twice the surface's or more, and with it the
    tolerance would let dust through. Read again over the surface found, it is not."""
    r, dust = _dust(_plane(5.0, 30.0), share=0.25)
    assert relative_noise(r.reshape(HEIGHT, WIDTH)) > 2 * 0.002
    keep, fig = _keep(r, min_neighbours=3)
    assert fig["noise_rel"] < 1.2 * 0.002
    assert keep[dust].mean() < 0.05


def test_an_unorganized_cloud_is_passed_through():
    r, _ = _dust(_plane(5.0, 0.0), share=0.1)
    keep, fig = surface_returns(RAYS * r[:, None], np.arange(r.size), r.size, 1)
    assert keep.all() and fig["pitch_rad"] == 0.0


def test_preprocess_drops_dust_and_says_so():
    """Through tof/preprocess: the dusty frame's notes name the returns dropped, a clear
    frame gets no note, and ``scatter_filter = false`` keeps every return."""
    import xarray as xr

    from rockcat.plugin import notes_of
    from rockcat.plugins.tof.preprocess import PreprocessParams, run

    def state(r):
        return xr.Dataset({"xyz": (("point", "xyz"), (RAYS * r[:, None]).astype(np.float32)),
                           "intensity": (("point",), np.full(r.size, 2000.0, np.float32)),
                           "raw_index": (("point",), np.arange(r.size, dtype=np.int32))},
                          attrs={"width": WIDTH, "height": HEIGHT, "scene_id": "t"})

    clear = _plane(5.0, 30.0)
    dusty, dust = _dust(clear, share=0.15)
    p = PreprocessParams(rock_around=False)
    out = run(state(dusty), p)
    assert any(n.startswith("scatter: ") for n in notes_of(out))
    assert (out["coarse_of_point"].values[dust] < 0).mean() > 0.75
    assert not any(n.startswith("scatter: ") for n in notes_of(run(state(clear), p)))
    off = run(state(dusty), PreprocessParams(rock_around=False, scatter_filter=False))
    assert (off["coarse_of_point"].values[dust] >= 0).mean() > 0.3  # kept: dust has neighbours in 3D
