"""A corpus of broken inputs: each makes only its own scene fail, with a one-line
error naming the file and the cause; the run finishes; other scenes are unaffected."""

import os

import numpy as np
import pytest

from corpus import edit_label, set_xyz
from rockcat.catalog.query import query
from rockcat.synth.archive import synth
from rockcat.synth.tof import render_frame
from rockcat.synth.tof_archive import write_pcd
from prefect_server import SERVER

pytestmark = [pytest.mark.slow, *SERVER]

PCD_HEAD = "VERSION 0.7\nFIELDS {f}\nSIZE {s}\nTYPE {t}\nCOUNT {c}\nWIDTH {w}\nHEIGHT 1\nPOINTS {w}\nDATA ascii\n"


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    out = tmp_path_factory.mktemp("corpus")
    synth(out, rover=12, tof=2, seed=21, size=128)
    root = out / "archive"
    ffls = sorted(root.rglob("*FFL*.IMG"))
    xyl = lambda p: p.with_name(p.name.replace("FFL", "XYL"))  # noqa: E731
    cases = {}

    data = ffls[0].read_bytes()
    ffls[0].write_bytes(data[: len(data) * 2 // 3])
    cases["truncated"] = (ffls[0], "truncated")
    edit_label(ffls[1], "RECORD_BYTES", "4096")
    cases["record_bytes"] = (ffls[1], "truncated")
    edit_label(ffls[2], "LINES", "512")
    cases["lines"] = (ffls[2], "truncated")
    edit_label(ffls[3], "SAMPLE_BITS", "12")
    cases["sample_type"] = (ffls[3], "unsupported SAMPLE_TYPE MSB_INTEGER with SAMPLE_BITS 12")
    edit_label(ffls[4], "LINES", "1000000000")
    cases["huge"] = (ffls[4], "implausible image size")
    edit_label(ffls[5], "^IMAGE", '("../../../../../../etc/passwd",1)')
    cases["outside_root"] = (ffls[5], "points outside the scanned root")
    edit_label(xyl(ffls[6]), "LINE_SAMPLES", "64")
    edit_label(xyl(ffls[6]), "LINES", "64")
    cases["size_mismatch"] = (xyl(ffls[6]), "XYZ is 64x64, image is 128x128")
    set_xyz(xyl(ffls[7]), lambda a: a * 0)
    cases["all_null_xyz"] = (xyl(ffls[7]), "no valid point (all null)")

    def nan_inf(a):
        a = a.copy()
        a[:, 10:20, 10:20] = np.nan
        a[:, 30, 30:40] = np.inf
        return a

    set_xyz(xyl(ffls[8]), nan_inf)
    cases["nan_inf_xyz"] = (xyl(ffls[8]), "NaN or infinite values in 110 pixels")
    bad_tof = root / "tof" / "bad-site" / "20260101T000000Z"
    bad_tof.mkdir(parents=True)
    (bad_tof / "empty.pcd").write_text(PCD_HEAD.format(f="x y z intensity", s="4 4 4 4", t="F F F F", c="1 1 1 1", w=0))
    cases["empty_pcd"] = (bad_tof / "empty.pcd", "no points")
    (bad_tof / "onepoint.pcd").write_text(PCD_HEAD.format(f="x y z", s="4 4 4", t="F F F", c="1 1 1", w=1) + "0 0 1\n")
    cases["pcd_one_point"] = (bad_tof / "onepoint.pcd", "fewer than 5 points")
    # capture.json names an intensity field the frames lack
    named = root / "tof" / "named-site" / "20260105T000000Z"
    f = render_frame(6)
    write_pcd(named / "frame_0000.pcd", f.xyz, f.intensity)
    (named / "capture.json").write_text('{"intensity_field": "amp"}')
    cases["pcd_named_field_missing"] = (named / "frame_0000.pcd", "no field 'amp' (capture.json intensity_field)")
    # another sensor's 8-bit intensities, every point under the SR4030-unit filter: not an
    # error, the relative rule applies (with a note), so the frame is among the good ones
    dim = render_frame(5)
    write_pcd(bad_tof.parent / "20260103T000000Z" / "dim8bit.pcd", dim.xyz, np.minimum(dim.intensity / 40.0, 255.0))
    # an x y z export without intensity: runs without the intensity filter, with a note
    bare = bad_tof.parent / "20260104T000000Z" / "xyzonly.pcd"
    bare.parent.mkdir(parents=True)
    bare.write_text(PCD_HEAD.format(f="x y z", s="4 4 4", t="F F F", c="1 1 1", w=int(np.isfinite(dim.xyz).all(-1).sum()))
                    + "".join(f"{x:.5f} {y:.5f} {z:.5f}\n" for x, y, z in dim.xyz.reshape(-1, 3)
                              if np.isfinite([x, y, z]).all()))
    (bad_tof / "garbage.pcd").write_bytes(b"\x89PNG\r\n\x1a\n" + os.urandom(2000))
    cases["pcd_garbage"] = (bad_tof / "garbage.pcd", "PCD header")
    # a frame in a folder whose name is not UTF-8: processed, stored with escapes
    weird = root / "tof" / os.fsdecode(b"caf\xe9-pit") / "20260102T000000Z"
    f = render_frame(3)
    write_pcd(weird / "frame_0000.pcd", f.xyz, f.intensity)
    # a symbolic-link loop in the tree
    os.symlink("..", root / "tof" / "loop")
    # two bad frames of one name in two captures: two failure records (issue #30 item 5)
    for stamp in ("20260106T000000Z", "20260107T000000Z"):
        d = root / "tof" / "twin-site" / stamp
        d.mkdir(parents=True)
        (d / "frame_0001.pcd").write_bytes(b"VERSION 0.7\nFIELDS x y z\nBROKEN\n")
        cases[f"twin_{stamp}"] = (d / "frame_0001.pcd", "PCD header")
    # capture.json as other tools write it: units a mapping, an unknown key (item 6): ok, noted
    mapped = root / "tof" / "mapped-site" / "20260108T000000Z"
    f = render_frame(7)
    write_pcd(mapped / "frame_0000.pcd", f.xyz, f.intensity)
    (mapped / "capture.json").write_text('{"units": {"xyz": "m", "intensity": "DN"}, "vendor": "acme", '
                                         '"world_from_sensor": "not a matrix"}')
    # a capture.json that cannot be parsed: each frame fails under its own name
    unparsable = root / "tof" / "unparsable-site" / "20260109T000000Z"
    for i in range(2):
        write_pcd(unparsable / f"frame_000{i}.pcd", f.xyz, f.intensity)
        cases[f"unparsable_{i}"] = (unparsable / f"frame_000{i}.pcd", "capture.json is not valid JSON")
    (unparsable / "capture.json").write_text('{"units": "m",')
    # a detached label naming FOO.IMG beside a link foo.img -> a real image outside the root:
    # the case-insensitive lookup re-checks the link's target (item 3)
    raw = ffls[11].read_bytes()
    text = raw[: raw.index(b"\r\nEND\r\n") + 7].decode()
    rb = int(text.split("RECORD_BYTES")[1].split("=")[1].split()[0])
    lr = int(text.split("LABEL_RECORDS")[1].split("=")[1].split()[0])
    pointer = int(text.split("^IMAGE ")[1].split("=")[1].split()[0])
    (out / "outside.dat").write_bytes(raw[(pointer - 1) * rb:])
    linked = root / "linked"
    linked.mkdir()
    os.symlink(out / "outside.dat", linked / "foo.img")
    label = text.replace(f"^IMAGE                          = {pointer}", '^IMAGE                          = ("FOO.IMG",1)')
    label = label.replace(f"LABEL_RECORDS                   = {lr}", "LABEL_RECORDS                   = 1")
    label = "\r\n".join(ln for ln in label.split("\r\n") if "IMAGE_HEADER" not in ln)
    own = ffls[11].stem[:2] + "9" + ffls[11].stem[3:]  # a product of its own (another clock count)
    label = label.replace(ffls[11].stem, own)
    lbl = linked / (own + ".LBL")
    lbl.write_text(label)
    cases["case_insensitive_link"] = (lbl, "points outside the scanned root")
    good = [p for i, p in enumerate(ffls) if i >= 9]
    return root, cases, good


def test_each_bad_input_fails_alone_with_a_clear_message(corpus, tmp_path):
    from rockcat.workflows.flow import reprocess

    root, cases, good = corpus
    s = reprocess(roots=[str(root)], catalog=str(tmp_path / "cat"), workers=0)
    rows = query(tmp_path / "cat", "SELECT scene_id, status, error, error_stage, source_paths FROM scenes").to_pylist()
    failed = [r for r in rows if r["status"] == "failed"]
    assert s["failed"] == len(cases) == len(failed)
    for name, (path, cause) in cases.items():
        hits = [r for r in failed if f"{path.parent.name}/{path.name}" in r["error"] and cause in r["error"]]
        assert len(hits) == 1, (name, [r["error"] for r in failed])
        assert "\n" not in hits[0]["error"]
    ok = {r["scene_id"] for r in rows if r["status"] == "ok"}
    for p in good:
        assert f"MER2:{p.stem}" in ok
    assert s["ok"] == len(good) + 6  # + 2 good TOF frames, the 8-bit, x y z only, non-UTF-8 and mapped ones
    (mapped,) = query(tmp_path / "cat", "SELECT status, notes FROM scenes WHERE scene_id LIKE '%mapped-site%'").to_pylist()
    assert mapped["status"] == "ok"
    assert any("keys not read: vendor" in n for n in mapped["notes"])
    assert any("world_from_sensor is not a finite 4 x 4" in n for n in mapped["notes"])
    twins = [r["scene_id"] for r in failed if "twin-site" in r["scene_id"]]
    assert len(twins) == 2 and len(set(twins)) == 2
    (dim,) = query(tmp_path / "cat", "SELECT status, notes FROM scenes WHERE scene_id LIKE '%dim8bit'").to_pylist()
    assert dim["status"] == "ok" and any("other units" in n for n in dim["notes"])
    (bare,) = query(tmp_path / "cat", "SELECT status, notes, n_rocks FROM scenes WHERE scene_id LIKE '%xyzonly'").to_pylist()
    assert bare["status"] == "ok" and any("no intensity field" in n for n in bare["notes"]) and bare["n_rocks"] > 0
    weird = [r for r in rows if "caf\\xe9-pit" in r["scene_id"]]
    assert len(weird) == 1 and weird[0]["status"] == "ok"
    # nothing outside the root was read: the passwd pointer was refused before opening
    assert not any("root:x:0" in (r["error"] or "") for r in rows)


def test_rerun_over_the_corpus_is_stable(corpus, tmp_path):
    from rockcat.workflows.engine import RunFailed
    from rockcat.workflows.flow import reprocess

    root, cases, _ = corpus
    cat = str(tmp_path / "cat")
    first = reprocess(roots=[str(root)], catalog=cat, workers=0)
    again = reprocess(roots=[str(root)], catalog=cat, workers=0)
    assert again["ok"] == 0 and again["failed"] == 0 and again["skipped"] == first["ok"] + first["failed"]
    with pytest.raises(RunFailed) as failed:  # every due scene failed: the run did not do its job
        reprocess(roots=[str(root)], catalog=cat, workers=0, retry_failed=True)
    retry = failed.value.summary
    assert retry["failed"] == len(cases) and retry["ok"] == 0 and retry["status"] == "failed"
    assert {f["kind"] for f in retry["failures"]} == {"input"}

