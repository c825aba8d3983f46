"""Site effects of the synthetic captures (synth/tof_site.py): wet patches darker and
noisier, dust returns near and in no boulder, ranges long beside walls; the frame
underneath unchanged."""

import copy
import json

import numpy as np
import pytest

from rockcat.synth.tof_drawpoint import render_drawpoint_frame
from rockcat.synth.tof_site import EFFECTS, MULTIPATH_M, apply_site_effects

SEED = 3


@pytest.fixture(scope="module")
def frames():
    """The same drawpoint frame clean and with each effect alone."""
    clean = render_drawpoint_frame(SEED)
    return clean, {e: apply_site_effects(copy.deepcopy(clean), (e,), SEED) for e in EFFECTS}


def _range(f):
    return np.linalg.norm(f.xyz.astype(float), axis=2)


def test_wet_patches_are_darker_and_noisier(frames):
    clean, by = frames
    wet = by["wet"]
    ratio = wet.intensity / np.maximum(clean.intensity, 1e-9)
    seen = clean.intensity > 0
    patch = (ratio < 0.99) & seen
    rec = wet.info["site_effects"]
    assert 0.05 < patch.mean() < 0.3
    assert np.allclose(ratio[patch], rec["wet_darkening"], rtol=1e-3)
    dr = _range(wet) - _range(clean)
    assert np.nanstd(dr[patch]) > 0.003 and np.allclose(dr[~patch & seen], 0.0)


def test_dust_returns_lie_in_front_and_belong_to_no_boulder(frames):
    clean, by = frames
    dusty = by["dust"]
    r0, r = _range(clean), _range(dusty)
    dust = np.nan_to_num(r0, nan=99.0) - np.nan_to_num(r, nan=99.0) > 0.3
    rec = dusty.info["site_effects"]
    assert dust.sum() == rec["dust_returns"] > 100
    assert r[dust].max() < max(c["range_m"] for c in rec["dust_clouds"]) + 1.5
    assert (dusty.instance[dust] == 0).all() and (dusty.info["surface"][dust] == 0).all()
    lost = np.isnan(r) & np.isfinite(r0)
    assert lost.sum() == rec["dropouts"] > 0
    for b in dusty.boulders:  # the truth counts only what the sensor saw of each boulder
        idx = np.asarray(b["point_indices"], int)
        assert b["visible_points"] == idx.size and not dust.ravel()[idx].any() and not lost.ravel()[idx].any()


def test_multipath_reads_long_beside_the_walls_only(frames):
    clean, by = frames
    mp = by["multipath"]
    dr = _range(mp) - _range(clean)
    wall = clean.info["surface"] > 0
    assert np.allclose(dr[wall], 0.0)
    assert 0.0 <= np.nanmin(dr) and np.nanmax(dr) <= MULTIPATH_M[1]
    assert np.nanmax(dr) > 0.5 * mp.info["site_effects"]["multipath_m"]


def test_no_effect_is_the_frame_as_rendered_and_an_unknown_one_is_refused(frames):
    a = frames[0]
    b = apply_site_effects(copy.deepcopy(a), (), SEED)
    assert np.array_equal(a.xyz, b.xyz, equal_nan=True) and np.array_equal(a.intensity, b.intensity)
    with pytest.raises(ValueError, match="rain"):
        apply_site_effects(a, ("rain",), SEED)


@pytest.mark.slow
def test_every_effect_keeps_the_points_on_the_rays_of_a_wider_sensor():
    wide = render_drawpoint_frame(SEED, pixels=(88, 72), fov=(70.0, 55.0))
    moved = apply_site_effects(copy.deepcopy(wide), EFFECTS, SEED)
    assert moved.info["site_effects"]["dust_returns"] > 0
    ok = np.isfinite(moved.xyz).all(axis=2) & np.isfinite(wide.xyz).all(axis=2)
    a, b = wide.xyz[ok].astype(float), moved.xyz[ok].astype(float)
    cos = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 0.01  # moved along the ray only


@pytest.mark.slow
def test_drawpoints_are_written_with_every_effect_unless_told(tmp_path):
    from rockcat.synth.tof_archive import write_tof

    write_tof(tmp_path / "a", seed=SEED, pile="drawpoint")
    write_tof(tmp_path / "c", seed=SEED)
    truth = {k: json.loads(next((tmp_path / k / "truth" / "tof").glob("*.json")).read_text()) for k in "ac"}
    assert truth["a"]["site_effects"]["effects"] == list(EFFECTS)
    assert "site_effects" not in truth["c"]


@pytest.mark.slow
def test_the_command_line_names_the_effects(tmp_path, capsys):
    from rockcat.cli import main

    assert main(["synth", str(tmp_path), "--rover", "0", "--tof", "1", "--seed", "2", "--tof-pile", "drawpoint",
                 "--tof-effects", "dust,wet"]) == 0
    truth = json.loads(next((tmp_path / "truth" / "tof").glob("*.json")).read_text())
    assert truth["site_effects"]["effects"] == ["dust", "wet"] and "multipath_m" not in truth["site_effects"]
    with pytest.raises(SystemExit):
        main(["synth", str(tmp_path / "x"), "--rover", "0", "--tof", "1", "--tof-effects", "fog"])
    assert "unknown effect(s) fog" in capsys.readouterr().err


def test_the_loaders_bucket_is_a_machine_part_nearer_than_the_pile():
    clean = render_drawpoint_frame(100004)  # a frame whose bucket is in view
    f = apply_site_effects(copy.deepcopy(clean), ("machine",), 100004)
    bucket = f.info["surface"] == 5
    rec = f.info["site_effects"]
    assert bucket.sum() == rec["machine_pixels"] > 1000
    assert (_range(f)[bucket] < np.nan_to_num(_range(clean), nan=np.inf)[bucket]).all()
    assert (f.instance[bucket] == 0).all()  # it hides what lies behind it, boulders too
    assert _range(f)[bucket].max() < 4.0
