"""The ``Scene`` record: one unit of work, built from labels alone at scan time."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

SCENE_KINDS = ("rover", "image", "tof")


@dataclass(frozen=True)
class Scene:
    """A scene found by a source plugin.

    ``paths`` are relative to ``root`` (primary input first, e.g. the FFL image, then
    its XYZ product). ``meta`` holds JSON-safe label metadata (product_id, mission,
    instrument, sol, site, drive, acquired_at, camera model, ...). ``input_hash`` is a
    BLAKE2b digest of every input file's bytes, so an unchanged scene is recognised
    whatever its modification time. The record is small and picklable: it is what
    travels to Dask workers.
    """

    scene_id: str
    kind: str
    source: str
    root: str
    paths: tuple[str, ...]
    input_hash: str
    meta: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)

    def __post_init__(self) -> None:
        if self.kind not in SCENE_KINDS:
            raise ValueError(f"scene kind must be one of {SCENE_KINDS}, not {self.kind!r}")

    def path(self, i: int = 0) -> Path:
        """Return the absolute path of input ``i`` (0 = primary)."""
        return Path(self.root) / self.paths[i]

    def to_json(self) -> str:
        """Return the record as a JSON string (round-trips through ``from_json``)."""
        return json.dumps(asdict(self), sort_keys=True, default=str)

    @classmethod
    def from_json(cls, text: str) -> "Scene":
        d = json.loads(text)
        d["paths"] = tuple(d["paths"])
        return cls(**d)


def safe_text(text: str) -> str:
    """Return ``text`` as valid UTF-8 for the catalogue: bytes of non-UTF-8 file names
    (held as surrogate escapes by Python) become ``\\xNN`` escapes."""
    return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def hash_files(paths: list[Path], chunk: int = 1 << 20) -> str:
    """Return a hex BLAKE2b-128 digest of the bytes of ``paths`` in order."""
    h = hashlib.blake2b(digest_size=16)
    for p in paths:
        h.update(p.name.encode("utf-8", "surrogateescape"))
        with open(p, "rb") as f:
            while block := f.read(chunk):
                h.update(block)
    return h.hexdigest()
