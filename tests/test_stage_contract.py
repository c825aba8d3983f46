"""The stage contract: each stage declares the state variables and attributes it
``requires``, ``uses`` when present and ``provides``; a configured pipeline is checked
against them when the configuration is read, and the built-in stages' declarations are
checked against what they really read and write."""

from __future__ import annotations

import numpy as np
import pytest

from rockcat.config import load_config, resolve
from rockcat.errors import ConfigError
from rockcat.plugin import KIND_PIPELINE, Stage, check_contract, sources, stages

#: attributes every loaded state carries for messages and notes (not part of any contract)
COMMON_ATTRS = ("scene_id", "source_path", "notes")


def _needs_edges(state, params):
    return state


def _stage(name: str, slot: str, requires=(), provides=()) -> Stage:
    from dataclasses import make_dataclass

    return Stage(name, slot, "0.1", make_dataclass("P", []), _needs_edges, requires=requires, provides=provides)


def test_a_mis_chained_pipeline_is_refused_when_the_configuration_is_read(monkeypatch):
    import rockcat.config as config

    odd = _stage("needs-edges", "rover/merge", requires=("edge_map", "segments"))
    every = dict(stages()) | {odd.name: odd}
    monkeypatch.setattr(config, "stages", lambda: every)
    monkeypatch.setattr(config, "stages_for", lambda slot: {n: s for n, s in every.items() if s.slot == slot})
    with pytest.raises(ConfigError) as e:
        resolve({"rover": {"merge": {"plugin": "needs-edges"}}})
    msg = str(e.value)
    assert msg.startswith("[rover.merge] plugin 'needs-edges' requires 'edge_map', which no source or earlier stage")
    assert "\n" not in msg and "segments" in msg.split("available there:")[1]  # one line, what is there


def test_the_order_of_the_slots_counts():
    late = _stage("late", "rover/segment", provides=("segments",))
    early = _stage("early", "rover/classify", requires=("segments",))
    check_contract("rover", [late, early])
    with pytest.raises(ConfigError, match=r"\[rover.classify\] plugin 'early' requires 'segments'"):
        check_contract("rover", [early, late])


def test_the_built_in_and_third_party_pipelines_pass():
    load_config(None)
    if "edge-shape" in stages():
        resolve({"rover": {"shape": {"plugin": "edge-shape"}}})


def _same(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return False
    if a.dtype.kind in "fc":
        return bool(np.allclose(a, b, equal_nan=True))
    return all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(a.ravel(), b.ravel())) \
        if a.dtype == object else bool(np.array_equal(a, b))


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    from rockcat.scan import scan_roots
    from rockcat.synth.archive import synth

    out = tmp_path_factory.mktemp("contract")
    synth(out, rover=1, tof=1, seed=5, size=256)
    return scan_roots([str(out / "archive")], load_config(None).enabled_sources()).scenes


@pytest.mark.slow
def test_built_in_stages_read_only_what_they_declare_and_provide_what_they_say(scenes):
    """Each stage runs once on the whole state and once on only what it declares
    (requires and uses, the index coordinates, the common attributes): the variables it
    provides must be there and identical, so it reads nothing undeclared."""
    cfg = load_config(None)
    assert {s.kind for s in scenes} == {"rover", "tof"}
    for scene in scenes:
        state = sources()[scene.source].load(scene)
        for rs in cfg.pipelines[KIND_PIPELINE[scene.kind]]:
            st = rs.stage
            full = st.run(state, rs.params)
            declared = set(st.requires) | set(st.uses)
            keep = [v for v in state.variables if v in declared or v in state.indexes]
            slim = state[[v for v in keep if v in state.data_vars]].assign_coords(
                {v: state[v] for v in keep if v in state.coords})
            slim.attrs = {k: v for k, v in state.attrs.items() if f"attrs.{k}" in declared or k in COMMON_ATTRS}
            out = st.run(slim, rs.params)
            for p in st.provides:
                if p.startswith("attrs."):
                    assert p[6:] in full.attrs, f"{rs.slot}: {p} declared but not provided"
                    assert out.attrs[p[6:]] == full.attrs[p[6:]], f"{rs.slot}: {p} depends on something undeclared"
                else:
                    assert p in full, f"{rs.slot}: {p} declared but not provided"
                    assert _same(out[p].values, full[p].values), f"{rs.slot}: {p} depends on something undeclared"
            added = set(full.variables) - set(state.variables) - set(full.indexes)
            assert added <= set(st.provides), f"{rs.slot} adds undeclared {sorted(added - set(st.provides))}"
            state = full
