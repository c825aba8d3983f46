"""Rocks where stereo has no range, measured through the camera model.

The left eye's first 20-40 columns, which the right eye does not see, and the
correlator's holes have no XYZ. A rock the image outlines there has no points, so
the range-based tests and sizes cannot see it. Its size can still be had from the
camera model and the ground next to it (the monocular construction of rock
counts from single images):

1. the local ground plane Z = A X + B Y + C is fitted to the XYZ points around the
   rock (the merge stage's fit: the points the scene ground model calls ground);
2. the rock's **base** is where the rays through the lowest pixel of each of its
   columns meet that plane (a rock's lowest outline in a downward-looking view is
   its contact with the ground in front);
3. the rock is taken as a silhouette standing on the ground half its width behind
   the base — its silhouette is traced about its middle — in the plane through that
   point facing the camera along the ground (normal: the line of sight projected on
   the ground plane);
4. every pixel of its footprint is cast on that plane, giving points whose extent
   across the line of sight is the rock's width and whose height above the ground
   plane is its height (the shape stage measures them as it measures stereo points).

Returns points in metres in the XYZ frame (Z down), NaN where a ray misses.
"""

from __future__ import annotations

import numpy as np

from rockcat.camera import CAHV


def _on_plane(origin: np.ndarray, rays: np.ndarray, normal: np.ndarray, offset: float) -> np.ndarray:
    """Return the points (n, 3) where ``rays`` (n, 3) from ``origin`` meet the plane
    ``normal . x = offset``; NaN where a ray is parallel to it or meets it behind."""
    den = rays @ normal
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (offset - origin @ normal) / den
    t = np.where(np.isfinite(t) & (t > 0), t, np.nan)
    return origin + t[:, None] * rays


def silhouette_points(rows: np.ndarray, cols: np.ndarray, camera: CAHV, plane: np.ndarray) -> np.ndarray:
    """Return the footprint pixels (``rows``, ``cols``) cast on the silhouette plane of a
    rock standing on the ground ``plane`` (A, B, C of Z = A X + B Y + C, Z down), as
    (n, 3) points in metres (see the module docstring); all NaN when the ground is
    not in front of the camera under the rock."""
    rows = np.asarray(rows)
    cols = np.asarray(cols)
    c = np.asarray(camera.c, float)
    a, b, cc = (float(x) for x in plane)
    norm = float(np.linalg.norm([a, b, -1.0]))
    g_normal = np.array([a, b, -1.0]) / norm  # the ground, upward normal: g_normal . x = -C / norm
    g_offset = -cc / norm
    nan = np.full((rows.size, 3), np.nan)
    order = np.lexsort((-rows, cols))  # per column, its lowest pixel first
    first = np.r_[True, cols[order][1:] != cols[order][:-1]]
    low = order[first]
    base = _on_plane(c, camera.rays(rows[low], cols[low]), g_normal, g_offset)
    base = base[np.isfinite(base).all(axis=1)]
    if len(base) == 0:
        return nan
    foot = np.median(base, axis=0)
    los = foot - c
    los -= (los @ g_normal) * g_normal  # along the ground
    if np.linalg.norm(los) == 0:
        return nan
    los /= np.linalg.norm(los)
    across = np.cross(g_normal, los)
    s = (base - foot) @ across
    half_width = 0.5 * float(s.max() - s.min())
    centre = foot + half_width * los
    return _on_plane(c, camera.rays(rows, cols), los, float(centre @ los))
