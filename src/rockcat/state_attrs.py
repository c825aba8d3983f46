"""Typed access to the scene state's structured attributes.

Sources store them in ``state.attrs`` as JSON text (an ``xarray.Dataset``'s attributes
must survive netCDF and pickling as plain values); stages and the catalogue read them
here, as objects, instead of parsing strings each. Every accessor takes a state or its
``attrs`` mapping and returns None when the attribute is absent.

* ``camera`` — the CAHV camera model (``rockcat.camera.CAHV``) in the frame of ``xyz``.
* ``to_level`` — 3 x 3 rotation of that frame into a local-level, Z-down frame.
* ``to_site`` — 4 x 4 transform of that frame into the fixed frame named by the
  ``site_frame`` attribute.
* ``up`` — TOF: the unit vector pointing up, in the sensor frame.
"""

from __future__ import annotations

import json
from typing import Any, Mapping

import numpy as np

from rockcat.camera import CAHV


def _attrs(obj: Any) -> Mapping[str, Any]:
    return obj.attrs if hasattr(obj, "attrs") else obj


def _array(obj: Any, name: str) -> np.ndarray | None:
    a = _attrs(obj)
    return np.asarray(json.loads(a[name]), float) if name in a else None


def camera(obj: Any) -> CAHV | None:
    """Return the state's camera model, or None."""
    a = _attrs(obj)
    return CAHV.from_dict(json.loads(a["camera"])) if "camera" in a else None


def camera_centre(obj: Any) -> np.ndarray:
    """Return the camera centre (m, in the frame of ``xyz``; the model's C, all a range
    needs); the origin without a model."""
    a = _attrs(obj)
    return np.asarray(json.loads(a["camera"])["c"], float) if "camera" in a else np.zeros(3)


def to_level(obj: Any) -> np.ndarray | None:
    """Return the 3 x 3 rotation into the local-level Z-down frame, or None."""
    return _array(obj, "to_level")


def to_site(obj: Any) -> np.ndarray | None:
    """Return the 4 x 4 transform into the site's fixed frame, or None."""
    return _array(obj, "to_site")


def up(obj: Any) -> np.ndarray | None:
    """Return the TOF frame's up vector (sensor frame), or None."""
    return _array(obj, "up")
