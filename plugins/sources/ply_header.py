"""PLY header parsing and checks, before Open3D sees the body.

A PLY frame (``ply``, ``format ascii|binary_little_endian|binary_big_endian 1.0``,
``element NAME COUNT`` with ``property TYPE NAME`` or ``property list CTYPE ITYPE NAME``
lines, ``end_header``) is checked for what Open3D would otherwise trust: the element
counts against :data:`MAX_POINTS`, the property types, x y z on the vertex element, and
for binary bodies the bytes the fixed-size elements need against the file's size (a
truncated body, or a header claiming 10^10 vertices, is one clear line naming the file).
"""

from __future__ import annotations

from pathlib import Path

from rockcat.errors import InputError

PLY_TYPES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2, "uint16": 2,
             "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4, "double": 8, "float64": 8}
FORMATS = ("ascii", "binary_little_endian", "binary_big_endian")
MAX_HEADER = 64 * 1024


def read_ply_header(path: Path, max_points: int) -> dict:
    """Return the checked header of a PLY file: ``format``, ``elements`` (name, count,
    [(property, type) or (property, (count type, item type))]), ``vertices`` and
    ``data_offset`` (bytes); raise :class:`InputError` naming the file and the problem."""
    with open(path, "rb") as f:
        head = f.read(MAX_HEADER)
    if not head.startswith(b"ply") or head[3:4] not in (b"\n", b"\r"):
        raise InputError(path, "not a PLY file (no 'ply' magic line)")
    end = head.find(b"end_header")
    if end < 0:
        raise InputError(path, f"PLY header has no end_header within {MAX_HEADER // 1024} KiB")
    nl = head.find(b"\n", end)
    if nl < 0:
        raise InputError(path, "PLY header is truncated after end_header")
    try:
        text = head[:end].decode("ascii")
    except UnicodeDecodeError:
        raise InputError(path, "PLY header is not ASCII text") from None
    fmt = None
    elements: list[list] = []
    for line in text.splitlines()[1:]:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format":
            if len(words) != 3 or words[1] not in FORMATS:
                raise InputError(path, f"PLY format line {line.strip()[:60]!r} is not one of {', '.join(FORMATS)}")
            fmt = words[1]
        elif words[0] == "element":
            try:
                count = int(words[2])
            except (IndexError, ValueError):
                raise InputError(path, f"PLY element line {line.strip()[:60]!r} has no integer count") from None
            if count < 0 or count > max_points:
                raise InputError(path, f"PLY element {words[1]} claims {count} items (at most {max_points})")
            elements.append([words[1], count, []])
        elif words[0] == "property":
            if not elements:
                raise InputError(path, "PLY property before any element")
            if len(words) == 5 and words[1] == "list":
                if words[2] not in PLY_TYPES or words[3] not in PLY_TYPES:
                    raise InputError(path, f"PLY list property {words[4]} has an unknown type")
                elements[-1][2].append((words[4], (words[2], words[3])))
            elif len(words) == 3 and words[1] in PLY_TYPES:
                elements[-1][2].append((words[2], words[1]))
            else:
                raise InputError(path, f"PLY property line {line.strip()[:60]!r} has an unknown type")
        else:
            raise InputError(path, f"PLY header has an unknown line {line.strip()[:40]!r}")
    if fmt is None:
        raise InputError(path, "PLY header has no format line")
    vertex = next((e for e in elements if e[0] == "vertex"), None)
    if vertex is None or vertex[1] == 0:
        raise InputError(path, "PLY has no vertices")
    names = [p[0] for p in vertex[2]]
    if not all(c in names for c in ("x", "y", "z")):
        raise InputError(path, f"PLY vertices have no x y z properties (properties: {' '.join(names)})")
    offset = nl + 1
    if fmt != "ascii":
        need = offset
        for name, count, props in elements:
            if any(isinstance(t, tuple) for _, t in props):
                break  # list elements have no fixed size: Open3D checks the rest
            need += count * sum(PLY_TYPES[t] for _, t in props)
        size = path.stat().st_size
        if size < need:
            raise InputError(path, f"PLY is truncated: {size} bytes, header needs {need}")
    return {"format": fmt, "elements": [tuple(e) for e in elements], "vertices": vertex[1], "data_offset": offset}
