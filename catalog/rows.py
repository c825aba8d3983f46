"""Turning a final scene state into ``rocks`` rows (``ROCKS_FILE_SCHEMA``)."""

from __future__ import annotations

import json
from datetime import datetime, timezone
from typing import Any

import numpy as np
import pyarrow as pa
import xarray as xr

from rockcat.catalog.coverage import to_site_matrix
from rockcat.catalog.schema import ROCKS_FILE_SCHEMA
from rockcat.scene import Scene, safe_text

_SCENE_LEVEL = ("product_id", "instrument", "sol", "site", "drive")


def parse_time(text: str | None) -> datetime | None:
    """Return a PDS time string (START_TIME, ISO 8601) as a UTC datetime, or None."""
    if not text:
        return None
    try:
        t = datetime.fromisoformat(str(text).replace("Z", "+00:00"))
    except ValueError:
        return None
    return t if t.tzinfo else t.replace(tzinfo=timezone.utc)


def _py(v: Any) -> Any:
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not np.isfinite(v):
        return None
    return v


def _fill_site(cols: dict[str, list], attrs, n: int) -> None:
    """Fill ``site_x/y/z_m`` and ``site_frame`` from the centroids and the state's
    ``to_site`` (4 x 4 matrix, JSON: the frame of x/y/z into the fixed frame named by
    ``site_frame``), when the source gave one."""
    m = to_site_matrix(attrs)
    if m is None or not n:
        return
    c = np.array([[np.nan if v is None else v for v in cols[k]] for k in ("x_m", "y_m", "z_m")], float)
    site = m[:3, :3] @ c + m[:3, 3:4]
    ok = np.isfinite(site).all(axis=0)
    for i, k in enumerate(("site_x_m", "site_y_m", "site_z_m")):
        cols[k] = [float(v) if good else None for v, good in zip(site[i], ok)]
    cols["site_frame"] = [attrs.get("site_frame") if good else None for good in ok]


def _fill_quality(cols: dict[str, list], attrs) -> None:
    """Fill ``pixel_scale_m`` and ``quality`` (``rockcat.catalog.quality``) from the
    rocks' ranges, widths and footprints and the state's camera model, when it has one."""
    from rockcat.catalog import quality

    focal = quality.focal_px(attrs)
    if focal is None or not cols["rock_id"]:
        return
    num = lambda name: np.array([np.nan if v is None else v for v in cols[name]], float)  # noqa: E731
    flags, scale = quality.check(num("range_m"), num("width_m"), num("bbox_col_max") - num("bbox_col_min") + 1,
                                 num("bbox_row_max") - num("bbox_row_min") + 1, focal)
    cols["quality"] = flags
    cols["pixel_scale_m"] = [float(v) if np.isfinite(v) else None for v in scale]


def is_image_only(state, scene) -> bool:
    """Return whether ``scene`` ran without 3-D data: a rover or image scene without an
    XYZ product (TOF frames are 3-D by nature). The one definition of the rocks' and the
    scenes' ``image_only`` column."""
    return scene.kind != "tof" and "xyz" not in state


def rocks_table(state: xr.Dataset, scene: Scene, pipeline_hash: str, run_id: str) -> pa.Table:
    """Return the rocks of ``state`` as a table with the catalogue's file schema.

    Every variable of the state on dimension ``rock`` whose name is a catalogue column
    fills that column; other per-rock variables (a third-party plugin's) go, as JSON,
    into ``extra``. Scene-level columns come from the scene's label metadata. Rows are
    ordered by the state's rock order, which the stages keep deterministic, so
    ``rock_id = <scene_id>:<n>`` is stable for unchanged input.
    """
    n = int(state.sizes.get("rock", 0))
    names = set(ROCKS_FILE_SCHEMA.names)
    per_rock = {k: v.values for k, v in state.data_vars.items() if v.dims[:1] == ("rock",) and v.ndim == 1}
    extra_vars = {k: v for k, v in per_rock.items() if k not in names}
    now = datetime.now(timezone.utc)
    meta = scene.meta
    image_only = is_image_only(state, scene)
    cols: dict[str, list] = {}
    for fld in ROCKS_FILE_SCHEMA:
        name = fld.name
        if name in per_rock:
            vals = per_rock[name]
            if pa.types.is_list(fld.type):
                cols[name] = [None if v is None else np.asarray(v).tolist() for v in vals]
            else:
                cols[name] = [_py(v) for v in vals]
        elif name == "rock_id":
            cols[name] = [f"{safe_text(scene.scene_id)}:{i:04d}" for i in range(n)]
        elif name == "scene_id":
            cols[name] = [safe_text(scene.scene_id)] * n
        elif name == "source_path":
            cols[name] = [safe_text(scene.paths[0])] * n
        elif name in _SCENE_LEVEL:
            v = meta.get(name)
            cols[name] = [safe_text(v) if isinstance(v, str) else v] * n
        elif name == "acquired_at":
            cols[name] = [parse_time(meta.get("acquired_at"))] * n
        elif name == "image_only":
            cols[name] = [image_only] * n
        elif name == "frame":
            frame = state.attrs.get("frame") or None
            cols[name] = [None if image_only else frame] * n
        elif name == "extra":
            cols[name] = [
                json.dumps({k: _py(v[i]) for k, v in extra_vars.items()}, default=str) if extra_vars else None
                for i in range(n)
            ]
        elif name == "pipeline_hash":
            cols[name] = [pipeline_hash] * n
        elif name == "run_id":
            cols[name] = [run_id] * n
        elif name == "processed_at":
            cols[name] = [now] * n
        else:
            cols[name] = [None] * n
    _fill_site(cols, state.attrs, n)
    if not image_only and scene.kind != "tof":
        _fill_quality(cols, state.attrs)
    arrays = []
    for fld in ROCKS_FILE_SCHEMA:
        vals = cols[fld.name]
        if pa.types.is_integer(fld.type):
            vals = [None if v is None else int(v) for v in vals]
        arrays.append(pa.array(vals, type=fld.type))
    return pa.Table.from_arrays(arrays, schema=ROCKS_FILE_SCHEMA)
