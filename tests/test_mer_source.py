"""MER/PDS3 source: scanning, pairing by product ID, loading with pdr conventions."""

import shutil

import numpy as np
import pytest

from rockcat.plugins.sources import mer
from rockcat.scan import list_files

pytestmark = pytest.mark.slow  # runs whole synthetic scenes or frames


def test_real_navcam_products_scan_as_image_only(real_mer):
    scenes = list(mer.scan(real_mer, list_files(real_mer)))
    assert len(scenes) == 4
    s = next(x for x in scenes if x.meta["product_id"] == "2N295043924FFLB1DNP1979L0M1")
    assert s.kind == "image"  # no XYZ beside it
    assert s.meta["sol"] == 1900 and (s.meta["site"], s.meta["drive"]) == (137, 231)
    assert s.meta["mission"] == "MER2" and s.meta["instrument"] == "NAVCAM_LEFT"
    assert abs(s.meta["solar_elevation_deg"] - 59.935) < 1e-6
    assert s.meta["camera"]["frame"] == "ROVER_FRAME" and len(s.meta["to_level"]) == 3


def test_real_image_loads_as_12_bit_dn(real_mer):
    s = next(iter(mer.scan(real_mer, list_files(real_mer))))
    ds = mer.load(s)
    dn = ds["image_dn"].values
    assert dn.shape == (1024, 1024) and dn.dtype == np.float32
    assert 0 < np.nanmax(dn) < 4096
    assert "xyz" not in ds


def test_pairing_ignores_case_and_producer_version(small_archive, tmp_path):
    src = small_archive / "archive"
    dst = tmp_path / "arch"
    shutil.copytree(src, dst)
    ffl = sorted(dst.rglob("*FFL*.IMG"))[0]
    xyl = ffl.with_name(ffl.name.replace("FFL", "XYL"))
    # lower-case file name, different producer/version characters on the XYZ
    ffl.rename(ffl.with_name(ffl.name.lower()))
    xyl.rename(xyl.with_name(xyl.name[:-6] + "N2.IMG"))
    scenes = [s for s in mer.scan(dst, list_files(dst)) if not hasattr(s, "problem")]
    kinds = sorted(s.kind for s in scenes)
    assert kinds == ["rover"] * 3


def test_synthetic_products_load_with_xyz_in_metres(small_archive):
    root = small_archive / "archive"
    s = sorted(mer.scan(root, list_files(root)), key=lambda x: x.scene_id)[0]
    ds = mer.load(s)
    xyz = ds["xyz"].values
    assert xyz.shape == (256, 256, 3) and ds["xyz"].attrs["frame"] == "ROVER_FRAME"
    assert np.isnan(xyz).any(axis=-1).any()  # nulls became NaN
    valid = np.isfinite(xyz).all(axis=-1)
    assert (np.nanmax(np.linalg.norm(xyz[valid], axis=-1)) < 60)


def test_detached_label_is_read(small_archive, tmp_path):
    """A detached .LBL whose ^IMAGE points at a raw file beside it."""
    root = small_archive / "archive"
    ffl = sorted(root.rglob("*FFL*.IMG"))[0]
    raw = ffl.read_bytes()
    text = raw[: raw.index(b"\r\nEND\r\n") + 7].decode()
    rb = int(text.split("RECORD_BYTES")[1].split("=")[1].split()[0])
    lr = int(text.split("LABEL_RECORDS")[1].split("=")[1].split()[0])
    pointer = int(text.split("^IMAGE ")[1].split("=")[1].split()[0])
    d = tmp_path / "det"
    d.mkdir()
    (d / (ffl.stem + ".DAT")).write_bytes(raw[(pointer - 1) * rb:])
    label = text.replace(f"^IMAGE                          = {pointer}", f'^IMAGE                          = ("{ffl.stem}.DAT",1)')
    label = label.replace(f"LABEL_RECORDS                   = {lr}", "LABEL_RECORDS                   = 1")
    label = "\r\n".join(ln for ln in label.split("\r\n") if "IMAGE_HEADER" not in ln)
    (d / (ffl.stem + ".LBL")).write_text(label)
    out = list(mer.scan(d, list_files(d)))
    assert len(out) == 1 and not hasattr(out[0], "problem"), out
    ds = mer.load(out[0])
    assert ds["image_dn"].shape == (256, 256)
    assert np.array_equal(ds["image_dn"].values, mer.load(
        next(x for x in mer.scan(root, list_files(root)) if x.meta["product_id"] == ffl.stem))["image_dn"].values)
