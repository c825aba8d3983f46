"""Compiled h-maxima of an integer image, equal to ``skimage.morphology.h_maxima``.

skimage computes the h-maxima as the pixels where ``f - R(f - h) >= h``, with ``R`` the
greyscale reconstruction by dilation under ``f`` (8-connected). That residue reaches
``h`` at a pixel ``x`` exactly when no pixel higher than ``x`` can be reached from it by
an 8-connected path staying above ``f(x) - h``: in the component of ``{f > f(x) - h}``
holding ``x``, ``f(x)`` is the maximum. Adding the pixels in decreasing order to a
union-find that keeps each component's maximum answers that for every pixel in
``O(n log n)`` — the plane-fit's touching-rock split calls it on hundreds of small
crops per scene, where skimage's set-up dominates.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _find(parent: np.ndarray, i: int) -> int:
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:  # path compression
        parent[i], i = root, parent[i]
    return root


@nb.njit(cache=True)
def _h_maxima(img: np.ndarray, h: int) -> np.ndarray:
    rows, cols = img.shape
    flat = img.ravel()
    n = flat.size
    out = np.zeros(n, np.uint8)
    if n == 0 or h > flat.max() - flat.min():
        return out.reshape(rows, cols)  # skimage: no h-maxima when h exceeds the range
    order = np.argsort(-flat.astype(np.int64), kind="mergesort")
    parent = np.full(n, -1, np.int64)  # -1: not added yet
    top = flat.astype(np.int64).copy()  # a root's component maximum
    added = 0
    for q in range(n):
        x = order[q]
        level = flat[x] - h + 1  # {f > f(x) - h} on integers
        while added < n and flat[order[added]] >= level:
            p = order[added]
            parent[p] = p
            r, c = p // cols, p % cols
            for dr in range(-1, 2):
                for dc in range(-1, 2):
                    rr, cc = r + dr, c + dc
                    if (dr == 0 and dc == 0) or rr < 0 or rr >= rows or cc < 0 or cc >= cols:
                        continue
                    nb_ = rr * cols + cc
                    if parent[nb_] < 0:
                        continue
                    a, b = _find(parent, p), _find(parent, nb_)
                    if a != b:
                        parent[b] = a
                        top[a] = max(top[a], top[b])
            added += 1
        out[x] = top[_find(parent, x)] == flat[x]
    return out.reshape(rows, cols)


def h_maxima(img: np.ndarray, h: int) -> np.ndarray:
    """Return the h-maxima of the integer image ``img`` for an integer height ``h >= 1``
    (same units as ``img``) as a uint8 mask: the regional maxima that rise at least ``h``
    above every path to a higher pixel, and the global maxima — ``skimage.morphology.h_maxima``
    with its default 3x3 footprint, pixel for pixel."""
    if h < 1:
        raise ValueError(f"h-maxima need an integer height h >= 1, got {h}")
    if not np.issubdtype(img.dtype, np.integer):
        raise TypeError(f"h-maxima need an integer image, got {img.dtype}")
    return _h_maxima(np.ascontiguousarray(img, dtype=np.int64), int(h))
