"""A re-scan reads only inputs whose size or modification time changed since they were
hashed (the stats are recorded with the digest in the scenes table); ``--verify`` reads
every byte."""

import dataclasses
import os

from rockcat.catalog.query import query
from rockcat.catalog.store import Catalog
from rockcat.plugin import sources
from rockcat.scan import scan_roots
from prefect_server import SERVER

pytestmark = SERVER


def _flip_a_byte(path, keep_mtime: bool) -> None:
    st = os.stat(path)
    data = bytearray(path.read_bytes())
    data[-1] ^= 0xFF  # same size, other content
    path.write_bytes(bytes(data))
    if keep_mtime:
        os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    else:
        os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))


def test_unchanged_inputs_are_not_read_again(tmp_path, archive_copy):
    from rockcat.workflows.flow import reprocess

    root, cat = archive_copy / "archive", tmp_path / "cat"
    assert reprocess(roots=[str(root)], catalog=str(cat), workers=0)["ok"] == 3
    rows = query(cat, "SELECT source_paths, input_stats FROM scenes").to_pylist()
    assert all(len(r["input_stats"]) == 2 * len(r["source_paths"]) for r in rows)
    known = Catalog(cat).known_hashes()
    res = scan_roots([root], sources(), known)
    assert known.reused == 3 and len(res.scenes) == 3
    fresh = scan_roots([root], sources())  # reading every byte gives the same digests
    assert {s.scene_id: s.input_hash for s in res.scenes} == {s.scene_id: s.input_hash for s in fresh.scenes}

    ffl = sorted(root.rglob("*FFL*.IMG"))[0]
    _flip_a_byte(ffl, keep_mtime=False)
    known = Catalog(cat).known_hashes()
    scan_roots([root], sources(), known)
    assert known.reused == 2  # the changed one was read
    again = reprocess(roots=[str(root)], catalog=str(cat), workers=0)
    assert again["ok"] == 1 and again["skipped"] == 2
    assert len(Catalog(cat).files("scenes")) == 1  # every run ends with its scenes records in one file
    assert query(cat, "SELECT count(*) FROM scenes").column(0)[0].as_py() == 3


def test_verify_reads_every_byte(tmp_path, archive_copy):
    from rockcat.workflows.flow import reprocess

    root, cat = archive_copy / "archive", tmp_path / "cat"
    reprocess(roots=[str(root)], catalog=str(cat), workers=0)
    _flip_a_byte(sorted(root.rglob("*FFL*.IMG"))[0], keep_mtime=True)  # a change the stats cannot see
    assert reprocess(roots=[str(root)], catalog=str(cat), workers=0)["skipped"] == 3
    verified = reprocess(roots=[str(root)], catalog=str(cat), workers=0, verify=True)
    assert verified["ok"] + verified["failed"] == 1 and verified["skipped"] == 2


def test_a_run_merges_its_rocks_parts_past_the_limit(tmp_path, small_archive, monkeypatch):
    from rockcat.catalog import compact
    from rockcat.workflows.flow import reprocess

    once, merged = tmp_path / "once", tmp_path / "merged"
    reprocess(roots=[str(small_archive / "archive")], catalog=str(once), workers=0)
    monkeypatch.setattr(compact, "MAX_ROCK_PARTS", 2)
    reprocess(roots=[str(small_archive / "archive")], catalog=str(merged), workers=0)
    files = Catalog(merged).files("rocks")
    assert len(Catalog(once).files("rocks")) == 3 and [f.name[:8] for f in files] == ["compact-"]
    sql = "SELECT rock_id, diameter_m, scene_id FROM rocks ORDER BY rock_id"
    assert query(once, sql).to_pylist() == query(merged, sql).to_pylist()


def test_a_second_scan_in_one_process_does_not_read_new_inputs_again(archive_copy):
    from rockcat.scene import KnownHashes

    root = archive_copy / "archive"
    first, second = KnownHashes(), KnownHashes()  # nothing recorded: a new archive
    a = scan_roots([root], sources(), first)
    b = scan_roots([root], sources(), second)
    assert first.reused == 0 and second.reused == 3  # rockcat run plans, then its flow scans
    assert [s.input_hash for s in a.scenes] == [s.input_hash for s in b.scenes]


def test_unchanged_products_are_not_even_parsed_again(tmp_path, archive_copy, monkeypatch):
    """A re-scan takes an unchanged MER scene's record from the catalogue: its labels are
    not parsed (15 ms each with pdr), unless an input changed or another version of the
    source recorded it."""
    from rockcat.plugins.sources import mer
    from rockcat.workflows.flow import reprocess

    root, cat = archive_copy / "archive", tmp_path / "cat"
    reprocess(roots=[str(root)], catalog=str(cat), workers=0)
    before = {s.scene_id: s for s in scan_roots([root], sources()).scenes}
    parsed = []
    real = mer.read_label
    monkeypatch.setattr(mer, "read_label", lambda p: parsed.append(p.name) or real(p))
    again = scan_roots([root], sources(), Catalog(cat).known_hashes())
    assert parsed == [] and len(again.scenes) == 3
    for s in again.scenes:  # the record as a fresh scan makes it (JSON: tuples come back as lists)
        assert s.to_json() == dataclasses.replace(before[s.scene_id], input_stats=s.input_stats).to_json()
    ffl = sorted(root.rglob("*FFL*.IMG"))[0]
    _flip_a_byte(ffl, keep_mtime=False)
    scan_roots([root], sources(), Catalog(cat).known_hashes())
    assert parsed == [ffl.name, ffl.name.replace("FFL", "XYL")]  # the changed scene's labels only
    parsed.clear()
    monkeypatch.setattr(mer, "VERSION", "9.9")  # another version of the source: every label again
    scan_roots([root], sources(), Catalog(cat).known_hashes())
    assert len(parsed) == 6


def test_an_unchanged_pds_exposure_is_not_parsed_again(tmp_path, monkeypatch):
    """A re-scan takes an unchanged PDS exposure's scene from the catalogue without
    parsing any of its labels (picture, XYZ, range map and the raw EDR left out alike);
    a label added to, changed in or gone from an exposure has that exposure read again,
    and only it. A table belongs to no exposure and is read each time."""
    import numpy as np

    from rockcat.plugins.sources import pds
    from rockcat.synth.rover import render
    from rockcat.workflows.flow import reprocess
    from tests.msl_products import write_product
    from tests.test_pds_source import _exposure

    root, cat = tmp_path / "archive", tmp_path / "cat"
    scene = render(3, 256)
    _exposure(root, scene)
    dn = scene.dn.astype(">i2")[None]
    write_product(root / "b" / "NLB_B.IMG", dn, sample_type="MSB_INTEGER", product_id="NLB_B",
                  camera=scene.camera, sclk="598492600.0000")
    reprocess(roots=[str(root)], catalog=str(cat), workers=0)
    fresh = {s.scene_id: s for s in scan_roots([root], sources()).scenes}
    assert set(fresh) == {"MSL:NLB_RDR", "MSL:NLB_B"}
    parsed = []
    real = pds.read_label
    monkeypatch.setattr(pds, "read_label", lambda p: parsed.append(p.name) or real(p))

    def rescan():
        parsed.clear()
        return {s.scene_id: s for s in scan_roots([root], sources(), Catalog(cat).known_hashes()).scenes}

    again = rescan()
    assert parsed == ["INDEX.LBL"]
    for sid, s in again.items():  # the record as a fresh scan makes it (JSON: tuples come back as lists)
        assert s.to_json() == dataclasses.replace(fresh[sid], input_stats=s.input_stats).to_json()
    exposure_a = ["NLB_EDR.LBL", "NLB_RDR.LBL", "NLB_RNG.LBL", "NLB_XYZ.LBL"]
    write_product(root / "rdr" / "NLB_UVW.IMG", np.zeros((3, 256, 256), ">f4"), sample_type="IEEE_REAL",
                  product_id="NLB_UVW", camera=scene.camera, derived="SURFACE_NORMAL_MAP")
    assert set(rescan()) == set(fresh) and sorted(parsed) == sorted(["INDEX.LBL", "NLB_UVW.LBL", *exposure_a])
    outcome = reprocess(roots=[str(root)], catalog=str(cat), workers=0)  # exposure a again, recorded with its new label
    assert (outcome["ok"], outcome["skipped"]) == (1, 1), outcome
    rescan()
    assert parsed == ["INDEX.LBL"]
    outcome = reprocess(roots=[str(root)], catalog=str(cat), workers=0)
    assert (outcome["ok"], outcome["skipped"]) == (0, 2), outcome
    (root / "rdr" / "NLB_RNG.LBL").unlink()  # a label gone
    assert set(rescan()) == set(fresh) and sorted(parsed) == sorted(
        ["INDEX.LBL", "NLB_UVW.LBL", *(n for n in exposure_a if n != "NLB_RNG.LBL")])
    b = root / "b" / "NLB_B.LBL"
    st = os.stat(b)
    os.utime(b, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))  # a label changed
    rescan()
    assert "NLB_B.LBL" in parsed and "NLB_EDR.LBL" in parsed  # b's own, and a's, not yet re-recorded
    monkeypatch.setattr(pds, "VERSION", "9.9")  # another version of the source: every label again
    rescan()
    assert len(parsed) == 6
