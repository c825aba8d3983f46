"""Human rock labels of real pictures: binary masks, AI4Mars class IDs, MarsScapes colours.

Every format is read into one :class:`Labels`: where rocks are, which pixels carry a
label at all (unlabelled pixels are left out of every figure), and which are labelled
open terrain (soil, sand, sky), on which a detection is a false alarm.

* **binary** (``mask_NAME.png`` or ``NAME_mask.png``): rock where the grey value is
  over 127; every pixel labelled; no terrain classes (every non-rock pixel counts as
  terrain).
* **AI4Mars** (``NAME.png``, one byte a pixel): 0 soil, 1 bedrock, 2 sand, 3 big rock,
  255 unlabelled (rover hardware, far field, what volunteers left out). Terrain is
  soil and sand; bedrock is labelled but neither rock nor terrain.
* **MarsScapes** (``NAME_color.png``, RGB): (255, 255, 0) rocks; (0, 0, 255) soil,
  (255, 0, 255) sand and (34, 56, 19) sky are terrain; (0, 0, 0) unknown is unlabelled;
  the other classes — (0, 255, 0) bedrock, (255, 0, 0) gravel, (170, 85, 0) the far
  background band under the sky, and tracks and shadows — are labelled non-rock but not
  open terrain. The shared data's README leaves which of red and magenta is sand and
  which gravel open; read off the pictures, red covers fields of pebbles and cobbles
  (local grey-level spread 15.8 in 7 x 7 windows, rocks 18.4) and magenta smooth sand
  (8.4), so red is gravel.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Literal

import numpy as np

from rockcat.errors import InputError

Format = Literal["binary", "ai4mars", "marsscapes"]

AI4MARS_ROCK = 3
AI4MARS_TERRAIN = (0, 2)  # soil, sand
AI4MARS_UNLABELLED = 255
MARSSCAPES_ROCK = (255, 255, 0)
MARSSCAPES_TERRAIN = ((0, 0, 255), (255, 0, 255), (34, 56, 19))  # soil, sand, sky
MARSSCAPES_SKY = (34, 56, 19)
MARSSCAPES_UNKNOWN = (0, 0, 0)


@dataclass
class Labels:
    """One picture's labels, all boolean arrays of the label's shape."""

    name: str
    format: Format
    rock: np.ndarray
    labelled: np.ndarray
    terrain: np.ndarray
    sky: np.ndarray


def label_name(path: Path) -> str:
    """Return the picture name a label file belongs to (``mask_``/``_mask``/``_color`` cut)."""
    stem = path.stem
    for prefix in ("mask_",):
        if stem.startswith(prefix):
            return stem[len(prefix):]
    for suffix in ("_mask", "_color"):
        if stem.endswith(suffix):
            return stem[: -len(suffix)]
    return stem


def _rgb_is(arr: np.ndarray, colour: tuple[int, int, int]) -> np.ndarray:
    return (arr[..., 0] == colour[0]) & (arr[..., 1] == colour[1]) & (arr[..., 2] == colour[2])


def guess_format(path: Path, arr: np.ndarray) -> Format:
    """Return the label format of ``arr`` read from ``path``: by the file name where it
    says (``mask``: binary, ``_color``: MarsScapes), else RGB is MarsScapes, and one
    byte a pixel with values in {0, 1, 2, 3, 255} is AI4Mars."""
    stem = path.stem
    if stem.startswith("mask_") or stem.endswith("_mask"):
        return "binary"
    if stem.endswith("_color") or (arr.ndim == 3 and arr.shape[-1] >= 3):
        return "marsscapes"
    if arr.ndim == 2 and set(np.unique(arr).tolist()) <= {0, 1, 2, 3, 255}:
        return "ai4mars"
    return "binary"


def read_labels(path: Path, fmt: Format | None = None) -> Labels:
    """Return the labels in ``path`` (format guessed unless given); raise
    :class:`InputError` naming the file when it cannot be read as that format."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            arr = np.asarray(im if im.mode in ("1", "L", "I", "I;16") else im.convert("RGB"))
    except (UnidentifiedImageError, OSError, ValueError) as e:
        raise InputError(path, f"not a readable label image ({e})") from None
    fmt = fmt or guess_format(path, arr)
    name = label_name(path)
    if fmt == "marsscapes":
        if arr.ndim != 3 or arr.shape[-1] < 3:
            raise InputError(path, f"MarsScapes labels are RGB, this is {arr.shape}")
        arr = arr[..., :3]
        rock = _rgb_is(arr, MARSSCAPES_ROCK)
        labelled = ~_rgb_is(arr, MARSSCAPES_UNKNOWN)
        terrain = np.zeros(rock.shape, bool)
        for c in MARSSCAPES_TERRAIN:
            terrain |= _rgb_is(arr, c)
        return Labels(name, fmt, rock, labelled, terrain, _rgb_is(arr, MARSSCAPES_SKY))
    if arr.ndim == 3:
        arr = arr[..., 0]
    if fmt == "ai4mars":
        rock = arr == AI4MARS_ROCK
        labelled = arr != AI4MARS_UNLABELLED
        terrain = np.isin(arr, AI4MARS_TERRAIN)
        return Labels(name, fmt, rock, labelled, terrain, np.zeros(rock.shape, bool))
    rock = arr > 127
    return Labels(name, fmt, rock, np.ones(rock.shape, bool), ~rock, np.zeros(rock.shape, bool))


def nearest(mask: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Return ``mask`` resampled to ``shape`` by taking, for each output pixel, the input
    pixel under its centre (labels and masks are never interpolated)."""
    rr = np.minimum(((np.arange(shape[0]) + 0.5) * mask.shape[0] / shape[0]).astype(int), mask.shape[0] - 1)
    cc = np.minimum(((np.arange(shape[1]) + 0.5) * mask.shape[1] / shape[1]).astype(int), mask.shape[1] - 1)
    return mask[np.ix_(rr, cc)]


def label_files(directory: Path) -> Iterator[Path]:
    """Yield the PNG label files under ``directory`` in name order."""
    yield from sorted(p for p in directory.rglob("*.png") if not p.name.startswith("."))
