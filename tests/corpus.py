"""Builders of broken inputs for the reliability tests (generated, never committed)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np


def label_bounds(path: Path) -> tuple[bytes, int]:
    """Return (label text up to END, size of the label area in bytes)."""
    raw = path.read_bytes()
    end = raw.index(b"\r\nEND\r\n") + 7
    rb = int(re.search(rb"RECORD_BYTES\s*=\s*(\d+)", raw).group(1))
    lr = int(re.search(rb"LABEL_RECORDS\s*=\s*(\d+)", raw).group(1))
    return raw[:end], rb * lr


def edit_label(path: Path, key: str, value: str, nth: int = 0) -> None:
    """Set the ``nth`` occurrence of ``key`` in an attached label, keeping every offset."""
    raw = path.read_bytes()
    text, size = label_bounds(path)
    pat = re.compile(rb"(^[ \t]*" + re.escape(key.encode()) + rb"[ \t]*=[ \t]*)([^\r\n]*)", re.M)
    matches = list(pat.finditer(text))
    m = matches[nth]
    new = text[: m.start(2)] + value.encode() + text[m.end(2):]
    if len(new) > size:
        raise ValueError("edited label does not fit its records")
    path.write_bytes(new.ljust(size, b" ") + raw[size:])


def image_offset(path: Path) -> int:
    raw = path.read_bytes()
    rb = int(re.search(rb"RECORD_BYTES\s*=\s*(\d+)", raw).group(1))
    ptr = int(re.search(rb"\^IMAGE\s*=\s*(\d+)", raw).group(1))
    return (ptr - 1) * rb


def set_xyz(path: Path, fn) -> None:
    """Rewrite the XYZ samples of a product with ``fn(array (3, l, s)) -> array``."""
    raw = bytearray(path.read_bytes())
    off = image_offset(path)
    arr = np.frombuffer(bytes(raw[off:]), ">f4").copy()
    n = arr.size // 3
    side = int(np.sqrt(n))
    arr = fn(arr.reshape(3, side, side)).astype(">f4")
    raw[off:] = arr.tobytes()
    path.write_bytes(bytes(raw))
