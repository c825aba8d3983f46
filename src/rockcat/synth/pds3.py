"""Writing PDS3 products with attached labels, laid out like MER RDRs."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "TRUE" if v else "FALSE"
    if isinstance(v, (tuple, list)):
        return "(" + ",".join(_fmt(x) for x in v) + ")"
    if isinstance(v, float):
        text = f"{v:.7g}" if abs(v) < 1e7 else f"{v:.6e}"
        return text if any(ch in text for ch in ".en") else text + ".0"
    return str(v)


def render_label(items: list[tuple[str, Any]]) -> str:
    """Return PDS3 label text; ``("GROUP", name)`` / ``("END_GROUP", name)`` etc. nest."""
    lines, indent = [], 0
    for key, value in items:
        if key in ("END_GROUP", "END_OBJECT"):
            indent -= 2
        pad = " " * indent
        lines.append(f"{pad}{key:<{max(32 - indent, 1)}}= {_fmt(value)}")
        if key in ("GROUP", "OBJECT"):
            indent += 2
    return "\r\n".join(lines) + "\r\nEND\r\n"


def write_product(path: Path, head: list[tuple[str, Any]], body: list[tuple[str, Any]],
                  image: np.ndarray, header_text: str | None = None) -> None:
    """Write an attached-label PDS3 product with an optional VICAR header object.

    ``image`` is (bands, lines, samples) in its on-disk dtype (big-endian). Record
    length is one image line; the label, header and image start on record
    boundaries as in MER RDRs. ``head`` comes before the pointers, ``body`` after.
    """
    bands, lines, samples = image.shape
    record_bytes = samples * image.dtype.itemsize
    header = (header_text or "").encode("ascii")
    header_records = -(-len(header) // record_bytes) if header else 0
    label_records = 1
    while True:
        items = [("PDS_VERSION_ID", "PDS3"), ("RECORD_TYPE", "FIXED_LENGTH"), ("RECORD_BYTES", record_bytes),
                 ("FILE_RECORDS", label_records + header_records + bands * lines), ("LABEL_RECORDS", label_records)]
        if header:
            items.append(("^IMAGE_HEADER", label_records + 1))
        items.append(("^IMAGE", label_records + header_records + 1))
        items += head + body
        if header:
            items += [("OBJECT", "IMAGE_HEADER"), ("HEADER_TYPE", "VICAR2"), ("INTERCHANGE_FORMAT", "ASCII"),
                      ("BYTES", len(header)), ("^DESCRIPTION", '"VICAR2.TXT"'), ("END_OBJECT", "IMAGE_HEADER")]
        text = render_label(items).encode("ascii")
        need = -(-len(text) // record_bytes)
        if need == label_records:
            break
        label_records = need
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        f.write(text.ljust(label_records * record_bytes, b" "))
        if header:
            f.write(header.ljust(header_records * record_bytes, b" "))
        f.write(np.ascontiguousarray(image).tobytes())


def vicar_header(lines: int, samples: int, bands: int, fmt: str) -> str:
    """Return a minimal VICAR2 header text like the one MER RDRs embed."""
    return (f"LBLSIZE=2048 FORMAT='{fmt}' TYPE='IMAGE' BUFSIZ=20480 DIM=3 EOL=0 RECSIZE={samples * 2} "
            f"ORG='BSQ' NL={lines} NS={samples} NB={bands} N1={samples} N2={lines} N3={bands} N4=0 NBB=0 NLB=0 "
            "HOST='JAVA' INTFMT='HIGH' REALFMT='IEEE' BHOST='JAVA' BINTFMT='HIGH' BREALFMT='IEEE' "
            "BLTYPE='' COMPRESS='NONE' EOCI1=0 EOCI2=0")
