"""One boulder on a plain pile face, placed as a hard case asks: nearly flush, a slab seen
edge-on, behind the crest, near the range limit. Rendered by the heap renderer's ray
caster (``synth.tof._render``: the SR4030's pixels, range noise, mixed pixels and stray
returns) and written as a capture the TOF source reads."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from rockcat.synth import heightmap
from rockcat.synth.rover import _facets
from rockcat.synth.tof import FOV_DEG, HEIGHT, WIDTH, _render
from rockcat.synth.tof_archive import write_frame

CELL = 0.02  # heightfield grid (m)


def pile_face(slope_deg: float = 35.0, crest_m: float | None = None, seed: int = 0):
    """Return (heights (Z-down grid), x0, y0, surface(x, y)) of a pile face rising from its
    toe at y = 0 away from the sensor at ``slope_deg``, with cobbles; with ``crest_m``, it
    peaks at that height and falls away behind at the same slope."""
    rng = np.random.default_rng(seed)
    x0, y0 = -4.0, -4.0
    gy = (y0 + CELL * np.arange(500))[:, None] * np.ones((1, 400))
    t = np.tan(np.radians(slope_deg))
    hm = np.clip(t * gy, 0.0, None)
    if crest_m is not None:
        hm = np.clip(np.minimum(hm, 2 * crest_m - t * gy), 0.0, None)
    # cobbles, 0.08-0.24 m: texture a boulder is told from
    hm = heightmap.add_cobbles(hm, x0, y0, CELL, rng, 500, (-3.5, 3.5), (0.0, 5.5), (0.04, 0.12)).astype(np.float64)

    def surface(x, y):
        return float(heightmap.sample(hm, x0, y0, CELL, x, y))

    return hm, x0, y0, surface


def boulder(surface, x: float, y: float, dims_m: tuple[float, float, float], embed: float,
            turn: np.ndarray | None = None, angular: bool = True, seed: int = 0) -> dict:
    """Return a boulder of full dimensions ``dims_m`` (m, its own axes) at (x, y) on
    ``surface``, sunk by ``embed`` of its height, turned by the rotation matrix ``turn``
    (default: none), faceted when ``angular``."""
    rng = np.random.default_rng(seed)
    ax = np.asarray(dims_m, float) / 2
    fac = np.zeros((8, 4))
    f = _facets(rng, ax, angular)
    fac[: len(f)] = f
    rot = np.eye(3) if turn is None else np.asarray(turn, float)
    half_height = float(np.sqrt(np.sum((rot[2] * ax) ** 2)))  # the turned ellipsoid's half extent in Z
    centre = np.array([x, y, -(surface(x, y) + half_height * (1 - 2 * embed))])
    return {"centre": centre, "axes": ax, "rot": rot, "facets": fac, "nf": len(f), "d": float(max(dims_m)),
            "embed": embed, "mound": False, "refl": 1.0}


def sensor_at(distance_m: float, height_m: float, aim: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Return (position, axes) of a sensor ``distance_m`` in front of the toe and
    ``height_m`` up, looking at the world point ``aim`` (Z down)."""
    pos = np.array([0.0, -distance_m, -height_m])
    fwd = np.asarray(aim, float) - pos
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 0.0, -1.0])
    right /= np.linalg.norm(right)
    return pos, np.column_stack([right, np.cross(fwd, right), fwd])


def write_case(out: Path, seed: int, face, solids: list[dict], pos: np.ndarray, rot: np.ndarray,
               noise_scale: float = 1.0) -> dict:
    """Render the pile ``face`` (``pile_face``) with ``solids`` from the sensor at ``pos``,
    ``rot`` and write it as capture ``seed`` under ``out``; return its truth."""
    hm, x0, y0, surface = face
    slope = float(np.max(np.hypot(*np.gradient(hm, CELL)))) * 1.2 + 0.1
    rng = np.random.default_rng(seed)
    frame = _render(rng, hm, x0, y0, CELL, slope, surface, pos, rot, solids, WIDTH, HEIGHT, noise_scale, FOV_DEG)
    write_frame(out, frame, seed, "hard case", noise_scale)
    return json.loads(next((Path(out) / "truth" / "tof").glob("*.json")).read_text())
