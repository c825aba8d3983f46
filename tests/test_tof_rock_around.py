"""The rock around a pile (tof/pile.py): a drawpoint's walls, roof and brow are found
by physics — steeper than a pile can stand and flat at the scale of metres — and no
boulder is reported on them; a pile alone has none."""

import numpy as np
import pytest

from rockcat.plugins.tof.pile import pile_mask, rock_around

UP = np.array([0.0, -1.0, 0.0])  # sensor frame: x right, y down, z forward


def _scene(seed: int = 0):
    """A pile face at 38 degrees with cobbles and two boulders, a rough vertical wall on
    its right and a rough roof over it, sampled on a 3 cm grid as coarse voxels are."""
    rng = np.random.default_rng(seed)
    g = np.arange(-2.0, 2.0, 0.03)
    u, v = np.meshgrid(g, np.arange(0.0, 3.0, 0.03))
    # the pile: rising away from the sensor (z forward) at the angle of repose, 1.8 m below the sensor
    x, z = u.ravel(), 4.0 + v.ravel()
    height = np.tan(np.radians(38)) * v.ravel() + 0.04 * rng.standard_normal(x.size)
    pile = np.column_stack([x, 1.8 - height, z])
    for cx, cz, r in ((-0.8, 4.8, 0.35), (0.4, 5.6, 0.3)):  # boulders
        d = np.hypot(pile[:, 0] - cx, pile[:, 2] - cz)
        pile[:, 1] -= np.sqrt(np.clip(r * r - d * d, 0, None))
    pile = pile[pile[:, 0] < 1.9]
    bumps = lambda a, b: 0.08 * np.sin(5 * a + 1) * np.cos(4 * b)  # noqa: E731 - blasted rock
    wy, wz = np.meshgrid(np.arange(-1.6, 1.8, 0.03), np.arange(4.0, 7.0, 0.03))
    wall = np.column_stack([1.95 + bumps(wy.ravel(), wz.ravel()), wy.ravel(), wz.ravel()])
    rx, rz = np.meshgrid(np.arange(-1.9, 1.9, 0.03), np.arange(5.5, 7.5, 0.03))
    roof = np.column_stack([rx.ravel(), -1.6 + bumps(rx.ravel(), rz.ravel()), rz.ravel()])
    return pile, wall, roof


def test_walls_and_roof_are_found_and_the_pile_with_its_boulders_is_not():
    pile, wall, roof = _scene()
    pts = np.vstack([pile, wall, roof])
    found, pieces = rock_around(pts, UP)
    on_pile = found[: len(pile)].mean()
    on_wall = found[len(pile): len(pile) + len(wall)].mean()
    on_roof = found[len(pile) + len(wall):].mean()
    assert on_pile < 0.02 and on_wall > 0.8 and on_roof > 0.8
    assert {k for k, _ in pieces} == {"wall", "roof"}


def _opening():
    """A drawpoint's opening as one connected piece of rough rock, five planes meeting at
    its corners: the drive's wall facing the sensor with the opening cut into it, the
    drive's roof over it, and the drawpoint's two side walls and roof inside."""
    bumps = lambda a, b: 0.08 * np.sin(5 * a + 1) * np.cos(4 * b)  # noqa: E731 - blasted rock
    s = 0.03
    fx, fy = (a.ravel() for a in np.meshgrid(np.arange(-3.5, 3.5, s), np.arange(-2.6, 1.8, s)))
    keep = ~((np.abs(fx) < 1.8) & (fy > -1.4))
    face = np.column_stack([fx[keep], fy[keep], 6.0 + bumps(fx[keep], fy[keep])])
    wy, wz = (a.ravel() for a in np.meshgrid(np.arange(-1.4, 1.8, s), np.arange(6.0, 9.0, s)))
    left, right = (np.column_stack([side * 1.8 + bumps(wy, wz), wy, wz]) for side in (-1, 1))
    rx, rz = (a.ravel() for a in np.meshgrid(np.arange(-1.8, 1.8, s), np.arange(6.0, 9.0, s)))
    roof = np.column_stack([rx, -1.4 + bumps(rx, rz), rz])
    dx, dz = (a.ravel() for a in np.meshgrid(np.arange(-3.5, 3.5, s), np.arange(3.5, 6.0, s)))
    drive_roof = np.column_stack([dx, -2.6 + bumps(dx, dz), dz])
    return {"face": face, "left wall": left, "right wall": right, "roof": roof, "drive roof": drive_roof}


def test_every_plane_of_one_piece_bending_round_five_corners_is_found():
    """Up to issue #33's wide-angle drawpoint, four planes a piece: the face and roofs
    took them, and a side wall was left to seed a false boulder."""
    parts = _opening()
    found, pieces = rock_around(np.vstack(list(parts.values())), UP)
    start = np.cumsum([0] + [len(v) for v in parts.values()])
    share = {k: found[a:b].mean() for k, a, b in zip(parts, start[:-1], start[1:])}
    assert all(v > 0.85 for v in share.values()), share
    assert sorted(k for k, _ in pieces).count("wall") == 2


def test_a_wall_seen_along_its_length_is_linked_at_the_spacing_of_its_returns():
    """An SR4030 (4.3 mrad pixels) sees a side wall 6 m off at 75-80 degrees incidence:
    its returns lie 9 cm apart along it, more than ``link_m``. Linked within the spacing
    a surface at the frame's steepest kept incidence has (pitch / cos 80 deg per metre),
    the wall is one piece and found; the pile beside it stays pile."""
    pile, _, _ = _scene(3)
    bumps = lambda a, b: 0.08 * np.sin(5 * a + 1) * np.cos(4 * b)  # noqa: E731 - blasted rock
    wy, wz = (a.ravel() for a in np.meshgrid(np.arange(-1.6, 1.8, 0.03), np.arange(4.0, 8.0, 0.09)))
    wall = np.column_stack([1.95 + bumps(wy, wz), wy, wz])
    pts = np.vstack([pile, wall])
    for step, want in ((0.0, False), (0.00432 / np.cos(np.radians(80.0)), True)):
        found, _ = rock_around(pts, UP, grazing_step=step)
        assert (found[len(pile):].mean() > 0.8) == want, (step, found[len(pile):].mean())
        assert found[: len(pile)].mean() < 0.02


def test_a_pile_alone_has_no_rock_around_it():
    pile, _, _ = _scene(1)
    found, pieces = rock_around(pile, UP)
    assert not found.any() and pieces == []


@pytest.mark.slow
def test_no_boulder_on_the_walls_of_a_drawpoint(tmp_path):
    """A held-out drawpoint frame through the whole TOF pipeline: its notes name the rock
    found, and no reported boulder lies mostly on the truth's walls, roof or brow."""
    from rockcat.config import load_config
    from rockcat.process import run_pipeline
    from rockcat.scan import scan_roots
    from rockcat.synth.tof_archive import write_tof

    import json

    write_tof(tmp_path, seed=7, pile="drawpoint")
    truth = json.loads(next((tmp_path / "truth" / "tof").glob("*.json")).read_text())
    around = set().union(*(set(v) for k, v in truth["not_pile"].items() if k != "floor"))
    cfg = load_config(None)
    scene = scan_roots([str(tmp_path / "archive")], cfg.enabled_sources()).scenes[0]
    state, _ = run_pipeline(scene, cfg)
    assert any(n.startswith("pile: ") for n in state.attrs.get("notes", []))
    for idx in state["point_indices"].values:
        assert len(set(np.asarray(idx).tolist()) & around) <= 0.5 * len(idx)
    assert state.sizes.get("rock", 0) >= 1


def test_a_frame_that_would_be_mostly_rock_around_is_left_alone():
    """A pile seen with its up the wrong way looks like a roof from end to end: the search
    declines (with a note) instead of taking the whole pile away."""
    pile, _, _ = _scene(2)
    found, note = pile_mask(pile, -UP)
    assert not found.any() and "not applied" in note


def test_the_note_says_what_was_found():
    pile, wall, roof = _scene()
    found, note = pile_mask(np.vstack([pile, wall, roof]), UP)
    assert note.startswith(f"pile: {int(found.sum())} of ") and "wall" in note and "roof" in note
    assert pile_mask(pile, UP)[1] is None  # nothing found: no note


def test_a_rib_of_the_wall_is_taken_with_the_wall(monkeypatch):
    """Blasted rock is not one plane: a rib standing 0.18 m out of a wall has sides facing
    across the wall's normal, too narrow to be planes of their own, which the plane test
    leaves out (on drawpoint brows such strips seeded false boulders). The plane found grows
    over the steep points of its slab, so they are rock around the pile too; the pile,
    less steep than a pile can stand, is not grown onto."""
    from rockcat.plugins.tof import pile as pile_module

    pile, wall, _ = _scene()
    rib = (wall[:, 2] > 5.2) & (wall[:, 2] < 5.6)
    front = wall[rib] - [0.18, 0.0, 0.0]
    depth = np.arange(0.0, 0.18, 0.03)
    ys = np.unique(wall[:, 1])
    sides = np.array([(1.95 - d, y, z) for z in (5.2, 5.6) for d in depth for y in ys])
    pts = np.vstack([pile, wall[~rib], front, sides])
    on_sides = np.r_[np.zeros(len(pts) - len(sides), bool), np.ones(len(sides), bool)]
    found, _ = rock_around(pts, UP)
    assert found[on_sides].mean() > 0.97 and found[: len(pile)].mean() < 0.02
    monkeypatch.setattr(pile_module, "_grow", lambda points, normals, up, piece, centre, normal, p, link: piece)
    plane_only, _ = rock_around(pts, UP)
    assert plane_only[on_sides].mean() < 0.75  # the plane alone leaves a third of them
