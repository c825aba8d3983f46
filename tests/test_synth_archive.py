"""The synthetic archive: deterministic, labelled like the real products, truthful."""

import json

import numpy as np
import pdr
import pytest

from rockcat.synth.archive import synth


@pytest.mark.slow  # renders a whole archive twice
def test_same_seed_same_bytes(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    synth(a, 1, 0, seed=9, size=128)
    synth(b, 1, 0, seed=9, size=128)
    fa = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    assert fa == sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    for rel in fa:
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel


@pytest.mark.slow  # renders the small archive
def test_labels_match_the_real_products(small_archive, real_mer):
    real = pdr.read(str(sorted(real_mer.glob("*.IMG"))[0]))
    ffl = sorted((small_archive / "archive").rglob("*FFL*.IMG"))[0]
    syn = pdr.read(str(ffl))
    assert set(real.keys()) == set(syn.keys())  # LABEL, IMAGE_HEADER, IMAGE, DESCRIPTION
    assert syn["IMAGE"].dtype == real["IMAGE"].dtype == np.dtype(">i2")
    assert syn["IMAGE"].max() < 4096
    for key in ("LINES", "LINE_SAMPLES", "SAMPLE_TYPE", "SAMPLE_BITS", "BANDS", "BAND_STORAGE_TYPE"):
        assert type(syn.metadata["IMAGE"][key]) is type(real.metadata["IMAGE"][key]), key
    for key in ("ROVER_MOTION_COUNTER", "PLANET_DAY_NUMBER", "PRODUCT_ID", "INSTRUMENT_ID", "START_TIME"):
        assert key in syn.metadata
    g = syn.metadata["GEOMETRIC_CAMERA_MODEL"]
    assert g["MODEL_TYPE"] == "CAHV" and len(g["MODEL_COMPONENT_4"]) == 3
    assert "SOLAR_ELEVATION" in syn.metadata["SITE_DERIVED_GEOMETRY_PARMS"]
    xyl = pdr.read(str(ffl).replace("FFL", "XYL"))
    assert xyl["IMAGE"].shape == (3, 256, 256) and xyl["IMAGE"].dtype == np.dtype(">f4")
    assert xyl.metadata["DERIVED_IMAGE_PARMS"]["DERIVED_IMAGE_TYPE"] == "XYZ_MAP"


@pytest.mark.slow  # renders the small archive
def test_truth_lies_where_the_xyz_says(small_archive):
    for f in sorted((small_archive / "truth" / "rover").glob("*.json")):
        t = json.loads(f.read_text())
        inst = np.load(f.parent / t["mask"])["instance"]
        ffl = next((small_archive / "archive").rglob(t["product_id"] + ".IMG"))
        xyz = np.moveaxis(pdr.read(str(ffl).replace("FFL", "XYL"))["IMAGE"].astype(float), 0, -1)
        checked = 0
        for r in t["rocks"]:
            m = (inst == r["id"]) & np.any(xyz != 0, axis=-1)
            if m.sum() < 10 or r["range_m"] > 10:
                continue
            pts = xyz[m]
            # the rock's XYZ points lie within its size (+ stereo noise) of its centre
            d = np.linalg.norm(np.median(pts, axis=0) - np.asarray(r["centre_m"]))
            assert d < r["diameter_m"] + 0.05, (r["id"], d)
            checked += 1
        assert checked > 0
