"""The ``Scene`` record: one unit of work, built from labels alone at scan time."""

from __future__ import annotations

import hashlib
import json
import os
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Iterator

SCENE_KINDS = ("rover", "image", "tof")


@dataclass(frozen=True)
class Scene:
    """A scene found by a source plugin.

    ``paths`` are relative to ``root`` (primary input first, e.g. the FFL image, then
    its XYZ product). ``meta`` holds JSON-safe label metadata (product_id, mission,
    instrument, sol, site, drive, acquired_at, camera model, ...). ``input_hash`` is a
    BLAKE2b digest of every input file's bytes, so an unchanged scene is recognised
    whatever its modification time; ``input_stats`` the size (bytes) and modification
    time (ns) of each input when it was hashed, flattened (size, mtime, size, mtime, ...;
    empty when not measured). The record is small and picklable: it is what travels to
    Dask workers.
    """

    scene_id: str
    kind: str
    source: str
    root: str
    paths: tuple[str, ...]
    input_hash: str
    meta: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)
    input_stats: tuple[int, ...] = field(default=(), hash=False, compare=False)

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
        d["input_stats"] = tuple(d.get("input_stats") or ())
        return cls(**d)


def safe_text(text: str) -> str:
    """Return ``text`` as valid UTF-8 for the catalogue: bytes of non-UTF-8 file names
    (held as surrogate escapes by Python) become ``\\xNN`` escapes."""
    return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


@dataclass
class KnownHashes:
    """Digests recorded by earlier runs, by the inputs' absolute paths, with the files'
    stats when they were hashed (``recorded``); and the stats of what this scan hashed
    (``measured``), to be recorded in turn. With ``reuse`` false every byte is read."""

    recorded: dict[tuple[str, ...], tuple[tuple[int, ...], str]] = field(default_factory=dict)
    measured: dict[tuple[str, ...], tuple[int, ...]] = field(default_factory=dict)
    reused: int = 0
    reuse: bool = True
    #: the scene recorded for each primary input (absolute path): its inputs' absolute
    #: paths, their stats when hashed, the source version that found it, and its record
    scenes: dict[str, tuple[tuple[str, ...], tuple[int, ...], str | None, str]] = field(default_factory=dict)


_KNOWN: ContextVar[KnownHashes | None] = ContextVar("rockcat_known_hashes", default=None)
#: digests this process computed, by the same key and with the stats they were computed
#: at: a second scan in the process (``rockcat run`` plans before its flow scans) does not
#: read new inputs again
_COMPUTED: dict[tuple[str, ...], tuple[tuple[int, ...], str]] = {}


@contextmanager
def known_hashes(known: KnownHashes) -> Iterator[KnownHashes]:
    """Within the block, :func:`hash_files` returns a recorded digest without reading the
    files when their sizes and modification times are those recorded with it, and notes
    the stats of every set of files it sees."""
    token = _KNOWN.set(known)
    try:
        yield known
    finally:
        _KNOWN.reset(token)


def recorded_scene(primary: Path, source: str, source_version: str) -> Scene | None:
    """Return the scene an earlier run recorded for ``primary`` input (inside
    :func:`known_hashes`) when every one of its inputs has the size and modification
    time it was recorded with and the same version of the same source found it; else None.
    A source may then skip reading the labels (for a MER FFL, 15 ms of label parsing
    and its XYZ product's) the way :func:`hash_files` skips reading the bytes."""
    known = _KNOWN.get()
    hit = known.scenes.get(str(primary)) if known is not None and known.reuse else None
    if hit is None or hit[2] != source_version:
        return None
    paths, stats, _, record = hit
    try:
        if file_stats([Path(p) for p in paths]) != stats:
            return None
        scene = Scene.from_json(record)
    except (OSError, ValueError, TypeError, KeyError):
        return None
    if scene.source != source:
        return None
    known.measured[paths] = stats
    known.reused += 1
    return scene


def recorded_scenes_under(root: Path, source: str, source_version: str) -> list[Scene]:
    """Return the scenes an earlier run recorded under ``root`` that
    :func:`recorded_scene` would give for their primary inputs: every input unchanged,
    found by the same version of the same source. A source that groups many files into
    one scene (the ``pds`` source's exposures) starts from these."""
    known = _KNOWN.get()
    if known is None or not known.reuse:
        return []
    prefix = os.path.join(str(root), "")
    return [scene for primary in sorted(known.scenes) if primary.startswith(prefix)
            and (scene := recorded_scene(Path(primary), source, source_version)) is not None]


def file_stats(paths: list[Path]) -> tuple[int, ...]:
    """Return (size in bytes, modification time in ns) of each path, flattened."""
    out: list[int] = []
    for p in paths:
        st = os.stat(p)
        out += [st.st_size, st.st_mtime_ns]
    return tuple(out)


def hash_files(paths: list[Path], chunk: int = 1 << 20, names: tuple[str, ...] = ()) -> str:
    """Return a hex BLAKE2b-128 digest of the bytes of ``paths`` in order, and of
    ``names`` (more that the scene rests on without reading them: the ``pds`` source's
    other labels of an exposure); inside :func:`known_hashes`, the recorded digest when
    the files' stats are unchanged (with ``names``, a digest this process computed)."""
    known = _KNOWN.get()
    if known is not None:
        key = tuple(str(p) for p in paths)
        cache_key = key + (("\0", *names) if names else ())  # the catalogue records paths alone
        stats = file_stats(paths)  # before reading: a file written meanwhile looks changed next time
        known.measured[key] = stats
        for hit in (known.recorded.get(cache_key), _COMPUTED.get(cache_key)) if known.reuse else ():
            if hit is not None and hit[0] == stats:
                known.reused += 1
                return hit[1]
    digest = _digest(paths, chunk, names)
    if known is not None:
        _COMPUTED[cache_key] = (stats, digest)
    return digest


def _digest(paths: list[Path], chunk: int, names: tuple[str, ...] = ()) -> str:
    h = hashlib.blake2b(digest_size=16)
    for p in paths:
        h.update(p.name.encode("utf-8", "surrogateescape"))
        with open(p, "rb") as f:
            while block := f.read(chunk):
                h.update(block)
    for n in names:
        h.update(b"\0" + n.encode("utf-8", "surrogateescape"))
    return h.hexdigest()
