"""Pixels without a return written as (0, 0, 0), as many TOF drivers do instead of NaN:
they are not points at the sensor — the loader drops them with a note, the capture
merge treats them as no return, and the pipeline finds what it finds with NaN."""

import numpy as np
import pytest

from rockcat.config import resolve
from rockcat.plugins.sources import tof
from rockcat.plugins.sources.tof_capture import merge_frames
from rockcat.process import run_pipeline
from rockcat.scan import list_files
from rockcat.synth.tof_archive import write_pcd

pytestmark = pytest.mark.slow  # runs whole synthetic scenes or frames


@pytest.fixture(scope="module")
def frame():
    from rockcat.synth.tof import render_frame

    return render_frame(4)


def _load(root, xyz, intensity):
    cap = root / "site" / "20260301T000000Z"
    write_pcd(cap / "frame_0000.pcd", xyz, intensity, "binary")
    (scene,) = tof.scan(root, list_files(root))
    return scene, tof.load(scene)


def test_zero_points_load_as_missing_pixels(tmp_path, frame):
    xyz = frame.xyz.reshape(-1, 3)
    missing = ~np.isfinite(xyz).all(axis=1)
    assert missing.sum() > 100  # the rendered frame has pixels without a return
    zeroed = np.where(missing[:, None], 0.0, xyz).astype(np.float32)
    _, ds_nan = _load(tmp_path / "nan", frame.xyz, None)
    _, ds_zero = _load(tmp_path / "zero", zeroed.reshape(frame.xyz.shape), None)
    assert np.array_equal(ds_zero["raw_index"].values, ds_nan["raw_index"].values)
    np.testing.assert_array_equal(ds_zero["xyz"].values, ds_nan["xyz"].values)
    assert any(f"{int(missing.sum())} points at (0, 0, 0)" in n for n in ds_zero.attrs["notes"])
    assert ds_zero.attrs["up"] == ds_nan.attrs["up"]  # the up of the frame's plane is not pulled to the origin


@pytest.mark.parametrize("organized", [True, False])
def test_zero_points_change_no_boulder(tmp_path, frame, organized):
    """Organized, and unorganized (valid points and zeros only, as an export keeps them:
    there the frame's border comes from the points' view directions, x/z and y/z)."""
    xyz = frame.xyz.reshape(-1, 3)
    good = np.isfinite(xyz).all(axis=1)
    zeroed = np.where(good[:, None], xyz, 0.0).astype(np.float32)
    shape = frame.xyz.shape if organized else (1, -1, 3)  # one row: unorganized
    cfg = resolve({})
    found = []
    for name, pts in (("nan", (frame.xyz if organized else xyz[good].reshape(1, -1, 3))), ("zero", zeroed.reshape(shape))):
        scene, _ = _load(tmp_path / name, pts, None)
        state, _ = run_pipeline(scene, cfg)
        idx = [np.asarray(p) for p in state["point_indices"].values]
        if not organized and name == "zero":  # index the valid points, as the NaN-free export does
            rank = np.cumsum(good) - 1
            idx = [rank[i] for i in idx]
        found.append(sorted(tuple(i.tolist()) for i in idx))
    assert len(found[0]) >= 1
    assert found[0] == found[1]


def test_capture_merge_takes_zero_as_no_return():
    rng = np.random.default_rng(0)
    base = rng.uniform(1.0, 3.0, (12, 3)).astype(np.float32)
    frames = [base + rng.normal(0, 0.01, base.shape).astype(np.float32) for _ in range(3)]
    frames[0][5] = 0.0  # pixel 5: no return in the first frame
    merged, _, w, h = merge_frames([(f, np.full(12, 1000.0, np.float32), 4, 3) for f in frames])
    np.testing.assert_allclose(merged[5], np.median(np.stack([frames[1][5], frames[2][5]]), axis=0), atol=1e-6)
    assert (w, h) == (4, 3)
