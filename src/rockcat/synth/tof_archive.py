"""Writing TOF captures: organized PCD frames, ``capture.json`` and truth."""

from __future__ import annotations

import json
import time
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np

from rockcat.synth.tof import FOV_DEG, HEIGHT, SENSOR_DISTANCE_M, WIDTH, TofFrame, render_frame
from rockcat.synth.tof_drawpoint import SURFACES, render_drawpoint_frame
from rockcat.synth.tof_fragments import render_fragment_frame
from rockcat.synth.tof_site import EFFECTS, apply_site_effects

SITES = ("north-pit", "bench-3", "stope-12")


def write_pcd(path: Path, xyz: np.ndarray, intensity: np.ndarray | None, fmt: str = "binary",
              viewpoint: tuple[float, ...] = (0, 0, 0, 1, 0, 0, 0)) -> None:
    """Write an organized PCD (``x y z intensity`` float32, or ``x y z`` when
    ``intensity`` is None; WIDTH x HEIGHT) in ``ascii`` or ``binary``; NaN marks pixels
    without a return, as organized PCDs do. ``viewpoint``: the sensor pose in the points'
    frame (tx ty tz qw qx qy qz, PCL's VIEWPOINT)."""
    h, w = xyz.shape[:2]
    cols = [xyz.reshape(-1, 3)] + ([intensity.reshape(-1, 1)] if intensity is not None else [])
    data = np.concatenate(cols, axis=1).astype("<f4")
    k = data.shape[1]
    names = "x y z intensity" if k == 4 else "x y z"
    header = (
        "# .PCD v0.7 - Point Cloud Data file format\n"
        f"VERSION 0.7\nFIELDS {names}\nSIZE {' '.join(['4'] * k)}\n"
        f"TYPE {' '.join(['F'] * k)}\nCOUNT {' '.join(['1'] * k)}\n"
        f"WIDTH {w}\nHEIGHT {h}\nVIEWPOINT {' '.join(f'{v:.9g}' for v in viewpoint)}\nPOINTS {w * h}\nDATA {fmt}\n"
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        f.write(header.encode("ascii"))
        if fmt == "ascii":
            for row in data:
                f.write((" ".join("nan" if not np.isfinite(v) else f"{v:.5f}" for v in row) + "\n").encode())
        else:
            f.write(data.tobytes())


#: Intensity units a synthetic frame can be written in: the SR4030-like amplitude, or
#: the same returns as another sensor or tool would store them.
INTENSITY_UNITS = {
    "sr4030": lambda i: i,
    "8bit": lambda i: np.minimum(np.round(i / 40.0), 255.0),
    "unit": lambda i: i / 1.0e5,
    "none": lambda i: None,  # an x y z export
}


#: The synthetic piles: a heap with analytic boulders ray-cast on it (``tof``), a muck
#: pile deposited fragment by fragment and z-buffered (``tof_fragments``), and a
#: drawpoint with its walls, roof and brow in view (``tof_drawpoint``, held out from tuning).
PILES = {"heap": render_frame, "fragments": render_fragment_frame, "drawpoint": render_drawpoint_frame}
#: The site effects (``tof_site``) each pile has unless told otherwise: a drawpoint is wet,
#: dusty, has walls to bounce light off and is seen from a loader with its bucket; the
#: open piles are rendered clean.
DEFAULT_EFFECTS = {"heap": (), "fragments": (), "drawpoint": EFFECTS}


def write_tof(out: Path, seed: int, quicklook: bool = False, pixels: tuple[int, int] = (WIDTH, HEIGHT),
              noise_scale: float = 1.0, distance: tuple[float, float] = SENSOR_DISTANCE_M,
              intensity_units: str = "sr4030", pile: str = "heap", effects: tuple[str, ...] | None = None,
              fov: tuple[float, float] = FOV_DEG) -> dict:
    """Render TOF frame ``seed`` of a ``pile`` (``PILES``) into
    ``out/archive/tof/<site>/<timestamp>/`` with truth, on a sensor of ``pixels`` (width,
    height) over a field of view of ``fov`` (deg, across and down) with ``noise_scale`` x the SR4030-like range noise, its intensity in
    ``intensity_units`` (``INTENSITY_UNITS``), with the site ``effects`` (``tof_site``;
    None: the pile's ``DEFAULT_EFFECTS``)."""
    t0 = time.perf_counter()
    frame = PILES[pile](seed, pixels=pixels, noise_scale=noise_scale, distance=distance, fov=fov)
    effects = DEFAULT_EFFECTS[pile] if effects is None else tuple(effects)
    if effects:
        frame = apply_site_effects(frame, effects, seed, noise_scale)
    info = write_frame(out, frame, seed, pile, noise_scale, intensity_units, quicklook)
    return {**info, "total_s": time.perf_counter() - t0}


def _model(intensity_units: str, fov: list[float]) -> str:
    """Return the sensor's name for ``capture.json``: an SR4030 only with its intensity and
    field of view."""
    if intensity_units == "sr4030" and tuple(fov) == FOV_DEG:
        return "SR4030"
    return f"TOF ({fov[0]:g} x {fov[1]:g} deg, {intensity_units} intensity)"


def write_frame(out: Path, frame: TofFrame, seed: int, pile: str, noise_scale: float = 1.0,
                intensity_units: str = "sr4030", quicklook: bool = False) -> dict:
    """Write a rendered ``frame`` as capture ``seed`` (its site and time) under
    ``out/archive/tof/`` with its truth under ``out/truth/tof/``; return its scene id and
    boulder count."""
    out = Path(out)
    rng = np.random.default_rng(50_000 + seed)
    height, width = frame.intensity.shape
    site = SITES[seed % len(SITES)]
    when = datetime(2026, 3, 1, tzinfo=timezone.utc) + timedelta(hours=int(seed) * 7, minutes=int(rng.integers(0, 60)))
    stamp = when.strftime("%Y%m%dT%H%M%SZ")
    cap = out / "archive" / "tof" / site / stamp
    name = "frame_0000.pcd"
    write_pcd(cap / name, frame.xyz, INTENSITY_UNITS[intensity_units](frame.intensity),
              fmt="ascii" if seed % 4 == 3 else "binary")
    fov = frame.info.get("fov_deg", list(FOV_DEG))
    (cap / "capture.json").write_text(json.dumps({
        "model": _model(intensity_units, fov),
        "units": "m", "site": site, "captured_at": when.isoformat(),
        "width": width, "height": height, "fov_deg": fov,
        "sensor_to_world": frame.sensor_to_world.tolist(), "world_up": [0.0, 0.0, -1.0],
        "frames": [name],
    }, indent=1))
    surface = frame.info.pop("surface", None)
    not_pile = ({name: np.flatnonzero(surface.ravel() == k).tolist() for k, name in SURFACES.items()}
                if surface is not None and surface.any() else None)
    truth_dir = out / "truth" / "tof"
    truth_dir.mkdir(parents=True, exist_ok=True)
    scene_id = f"tof:{site}/{stamp}/frame_0000"
    (truth_dir / f"{site}_{stamp}_frame_0000.json").write_text(json.dumps({
        "truth_version": 1, "kind": "tof", "scene_id": scene_id, "product_id": f"{site}/{stamp}/frame_0000",
        "seed": seed, "pile": pile, "width": width, "height": height, "range_noise_scale": noise_scale,
        "boulders": frame.boulders, **frame.info, **({"not_pile": not_pile} if not_pile else {}),
    }))
    if quicklook:
        from rockcat.catalog.show_tof import render_cloud

        render_cloud(frame.xyz.reshape(-1, 3), frame.instance.ravel(), out / "quicklook" / f"tof_{site}_{stamp}.png",
                     title=f"{scene_id} (truth)")
    return {"product_id": scene_id, "rocks": len(frame.boulders)}
