"""A PDS3 image in any SAMPLE_TYPE alias of the PDS3 Standards (MSB / SUN / MAC / LSB /
PC / VAX integers of 8-32 bits, IEEE / PC reals of 32 and 64 bits) reads to the same
pixels; a sample size the reader cannot hold is refused naming the type."""

import re

import numpy as np
import pytest

from rockcat.plugins.sources import mer
from rockcat.scan import list_files

pytestmark = pytest.mark.slow  # builds a synthetic archive first


def _detached(ffl, d, stype: str, bits: int, dtype: str | None):
    """Write ``ffl``'s image as a detached product (.LBL + .DAT) whose samples are
    ``stype`` / ``bits``, stored as numpy ``dtype`` (None: the original bytes)."""
    raw = ffl.read_bytes()
    text = raw[: raw.index(b"\r\nEND\r\n") + 7].decode()
    rb = int(re.search(r"RECORD_BYTES\s*=\s*(\d+)", text).group(1))
    pointer = int(re.search(r"\^IMAGE\s*=\s*(\d+)", text).group(1))
    data = raw[(pointer - 1) * rb:]
    if dtype is not None:
        data = np.frombuffer(data[: 256 * 256 * 2], ">i2").astype(dtype).tobytes()
    d.mkdir(parents=True)
    (d / (ffl.stem + ".DAT")).write_bytes(data)
    text = re.sub(r"\^IMAGE(\s*)=\s*\d+", rf'^IMAGE\1= ("{ffl.stem}.DAT",1)', text)
    text = re.sub(r"LABEL_RECORDS(\s*)=\s*\d+", r"LABEL_RECORDS\1= 1", text)
    text = "\r\n".join(ln for ln in text.split("\r\n") if "IMAGE_HEADER" not in ln)
    at = re.search(r"^OBJECT\s*=\s*IMAGE\s*$", text, re.M).start()
    head, image = text[:at], text[at:]
    image, n_type = re.subn(r"SAMPLE_TYPE(\s*)=\s*\S+", rf"SAMPLE_TYPE\1= {stype}", image, count=1)
    image, n_bits = re.subn(r"SAMPLE_BITS(\s*)=\s*\d+", rf"SAMPLE_BITS\1= {bits}", image, count=1)
    assert n_type == n_bits == 1
    (d / (ffl.stem + ".LBL")).write_text(head + image)
    (scene,) = mer.scan(d, list_files(d))
    return scene


@pytest.mark.parametrize("stype, bits, dtype", [
    ("LSB_UNSIGNED_INTEGER", 16, "<u2"), ("PC_INTEGER", 16, "<i2"), ("VAX_UNSIGNED_INTEGER", 16, "<u2"),
    ("UNSIGNED_INTEGER", 16, ">u2"), ("SUN_INTEGER", 32, ">i4"), ("LSB_INTEGER", 32, "<i4"),
    ("IEEE_REAL", 64, ">f8"), ("PC_REAL", 32, "<f4"), ("FLOAT", 32, ">f4"),
])
def test_every_alias_reads_the_same_pixels(small_archive, tmp_path, stype, bits, dtype):
    ffl = sorted((small_archive / "archive").rglob("*FFL*.IMG"))[0]
    original = mer.load(_detached(ffl, tmp_path / "orig", "MSB_INTEGER", 16, None))["image_dn"].values
    other = mer.load(_detached(ffl, tmp_path / "other", stype, bits, dtype))["image_dn"].values
    assert original.max() > 0 and np.array_equal(other, original)


def test_a_sample_size_without_a_type_is_refused(small_archive, tmp_path):
    ffl = sorted((small_archive / "archive").rglob("*FFL*.IMG"))[0]
    problem = _detached(ffl, tmp_path / "p", "MSB_INTEGER", 12, None)  # refused at scan time
    assert "unsupported SAMPLE_TYPE MSB_INTEGER with SAMPLE_BITS 12" in problem.problem
    assert problem.path.endswith(".LBL")
