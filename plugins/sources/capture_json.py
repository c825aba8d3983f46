"""``capture.json``, the sidecar of a TOF capture directory, in the shapes tools write.

Read (every key optional):

* ``model`` (sensor model), ``site``, ``captured_at`` (ISO time), ``intensity_field``;
* ``units``: ``"m"``, ``"cm"`` or ``"mm"`` (also the words spelt out, ``"metres"``,
  ``"millimeters"``, ...), or a mapping with ``xyz`` or ``points`` giving one of those
  (``{"xyz": "m", "intensity": "DN"}``, as several drivers write it);
* the pose, a 4 x 4 sensor-to-world matrix (row-major nested lists, or 16 numbers),
  under ``sensor_to_world`` (rockcat's key) or ``world_from_sensor``;
* ``world_up``: the world's up direction (3 numbers; default +z);
* ``fov_deg``, ``width``, ``height``, ``frames``: a description of the sensor that the
  frames themselves carry, accepted without a note.

Anything else — unknown keys, a units word rockcat cannot read, a pose that is not a
finite 4 x 4 — is ignored with a note in each scene's record (the data decides instead:
units inferred from the ranges, up from the frame's plane). Only a file that cannot be
parsed at all fails, and then every frame of the capture, each under its own name.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from rockcat.errors import InputError

UNIT_WORDS = {"m": "m", "meter": "m", "meters": "m", "metre": "m", "metres": "m",
              "cm": "cm", "centimeter": "cm", "centimeters": "cm", "centimetre": "cm", "centimetres": "cm",
              "mm": "mm", "millimeter": "mm", "millimeters": "mm", "millimetre": "mm", "millimetres": "mm"}
UNIT_SCALE = {"m": 1.0, "cm": 0.01, "mm": 0.001}  # metres per unit
POSE_KEYS = ("sensor_to_world", "world_from_sensor")
TEXT_KEYS = ("model", "site", "captured_at", "intensity_field")
DESCRIPTIVE = {"fov_deg", "width", "height", "frames"}  # sensor description rockcat takes from the frames
KNOWN = set(TEXT_KEYS) | set(POSE_KEYS) | DESCRIPTIVE | {"units", "world_up"}


def _units(value, notes: list[str]) -> str | None:
    raw = value
    if isinstance(value, dict):
        value = next((value[k] for k in ("xyz", "points", "position", "positions") if k in value), None)
    if isinstance(value, str) and value.strip().lower() in UNIT_WORDS:
        return UNIT_WORDS[value.strip().lower()]
    notes.append(f"capture.json: units {json.dumps(raw)[:80]} not read (rockcat reads m, cm or mm), "
                 "so the units are inferred from the ranges")
    return None


def _pose(info: dict, notes: list[str]) -> list[list[float]] | None:
    key = next((k for k in POSE_KEYS if k in info), None)
    if key is None:
        return None
    try:
        m = np.asarray(info[key], float)
        if m.size == 16:
            m = m.reshape(4, 4)
    except (TypeError, ValueError):
        m = np.zeros(0)
    if m.shape != (4, 4) or not np.isfinite(m).all():
        notes.append(f"capture.json: {key} is not a finite 4 x 4 matrix, ignored (up from the frame's plane)")
        return None
    return m.tolist()


def _world_up(value, notes: list[str]) -> list[float] | None:
    try:
        v = np.asarray(value, float)
    except (TypeError, ValueError):
        v = np.zeros(0)
    if v.shape != (3,) or not np.isfinite(v).all() or np.linalg.norm(v) == 0:
        notes.append("capture.json: world_up is not 3 numbers, ignored (+z assumed)")
        return None
    return v.tolist()


def read_capture_json(folder: Path) -> dict:
    """Return the normalised sidecar of ``folder`` (keys ``model``, ``site``,
    ``captured_at``, ``intensity_field``, ``units``, ``sensor_to_world``, ``world_up``, each
    present only when read, and ``notes``: what was ignored), ``{"notes": []}`` without one;
    raise :class:`InputError` naming the file when it cannot be parsed."""
    f = folder / "capture.json"
    if not f.is_file():
        return {"notes": []}
    try:
        info = json.loads(f.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(f, f"capture.json is not valid JSON ({' '.join(str(e).split())})") from None
    if not isinstance(info, dict):
        raise InputError(f, "capture.json is not a JSON object")
    notes: list[str] = []
    out: dict = {}
    for k in TEXT_KEYS:
        v = info.get(k)
        if v is None:
            continue
        if isinstance(v, (str, int, float)) and not isinstance(v, bool):
            out[k] = str(v)
        else:
            notes.append(f"capture.json: {k} is not text, ignored")
    if info.get("units") is not None:
        units = _units(info["units"], notes)
        if units:
            out["units"] = units
    pose = _pose(info, notes)
    if pose is not None:
        out["sensor_to_world"] = pose
    if info.get("world_up") is not None:
        up = _world_up(info["world_up"], notes)
        if up is not None:
            out["world_up"] = up
    unknown = sorted(set(info) - KNOWN)
    if unknown:
        notes.append(f"capture.json: keys not read: {', '.join(unknown)[:200]}")
    out["notes"] = notes
    return out
