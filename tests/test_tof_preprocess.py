"""tof/preprocess (McKinnon & Marshall): weak returns dropped, 1 cm then 3 cm voxels,
normals toward the sensor, points without 5 neighbours in 0.1 m dropped."""

import numpy as np
import xarray as xr

from rockcat.plugins.tof.preprocess import PreprocessParams, run


def _frame():
    """A 0.6 m square wall 3 m in front of the sensor (at the origin, looking along +z),
    sampled every 5 mm at intensity 1000; every 7th sample a weak return (100); and one
    bright stray return alone in the air. Returns the state and masks of the weak and
    stray returns."""
    g = np.arange(-0.3, 0.3, 0.005)
    x, y = (a.ravel() for a in np.meshgrid(g, g))
    xyz = np.column_stack([x, y, np.full(x.size, 3.0)])
    xyz = np.vstack([xyz, [[0.0, 0.0, 2.0]]])
    intensity = np.full(len(xyz), 1000.0)
    weak = np.zeros(len(xyz), bool)
    weak[:-1:7] = True
    intensity[weak] = 100.0
    stray = np.zeros(len(xyz), bool)
    stray[-1] = True
    state = xr.Dataset({"xyz": (("point", "xyz"), xyz), "intensity": (("point",), intensity),
                        "raw_index": (("point",), np.arange(len(xyz), dtype=np.int32))},
                       attrs={"scene_id": "test", "width": len(xyz), "height": 1})  # unorganized
    return state, weak, stray


def test_weak_and_lone_returns_are_dropped_and_the_rest_kept():
    state, weak, stray = _frame()
    out = run(state, PreprocessParams())
    cop = out["coarse_of_point"].values
    assert (cop[weak] == -1).all()  # intensity under 500
    assert cop[stray][0] == -1  # no 5 neighbours within 0.1 m
    assert (cop[~weak & ~stray] >= 0).all()


def test_coarse_points_are_3_cm_voxel_means_with_normals_toward_the_sensor():
    state, weak, stray = _frame()
    out = run(state, PreprocessParams())
    c = out["cxyz"].values.astype(float)
    assert abs(len(c) - 20 * 20) <= 40  # a 0.6 m square on a 3 cm grid
    assert np.unique(np.floor(c[:, :2] / 0.03).astype(int), axis=0).shape[0] == len(c)  # one per voxel
    assert np.allclose(c[:, 2], 3.0, atol=1e-4)
    n = out["cnormal"].values
    assert np.allclose(n, [0.0, 0.0, -1.0], atol=1e-3)  # turned toward the sensor at the origin
    assert np.allclose(out["cintensity"].values, 1000.0)  # the kept returns' intensity, averaged
    assert out.attrs["coarse_voxel_m"] == 0.03
