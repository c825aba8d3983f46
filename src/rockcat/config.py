"""Pipeline configuration: which plugin fills each slot, with which parameters.

A configuration file is TOML with one table per slot of each pipeline::

    [rover.segment]
    plugin = "meanshift"        # optional: the default plugin of the slot
    range_radius = 8.0          # any other key overrides a parameter

    [tof.score]
    feature_sizes = [0.6, 0.4]

    [sources]
    enabled = ["mer", "tof"]    # optional: which source plugins scan (default: all but tof-capture)

Everything is checked before any scene runs; an unknown pipeline, slot, plugin or
parameter, or a value of the wrong type, raises :class:`ConfigError` naming what is
valid. The resolved configuration is canonical JSON; its hash (per pipeline) travels
with every catalogue row, so a changed parameter reprocesses exactly the scenes of
the pipeline it belongs to.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rockcat.errors import ConfigError
from rockcat.plugin import (PIPELINES, Stage, builtin_defaults, check_contract, make_params, sources, stages,
                            stages_for)


@dataclass(frozen=True)
class ResolvedStage:
    """One slot of a resolved pipeline: the plugin and its parameter instance."""

    slot: str
    stage: Stage
    params: Any

    def describe(self) -> dict[str, Any]:
        return {
            "slot": self.slot,
            "plugin": self.stage.name,
            "version": self.stage.version,
            "params": dataclasses.asdict(self.params),
        }


@dataclass(frozen=True)
class PipelineConfig:
    """The resolved configuration of every pipeline, plus the enabled sources."""

    pipelines: dict[str, tuple[ResolvedStage, ...]]
    source_names: tuple[str, ...]
    missing: tuple[str, ...] = ()  # slots with no installed plugin (pipeline unusable)
    _stages: dict[str, list] = dataclasses.field(default_factory=dict, init=False, repr=False, compare=False)

    def describe(self, pipeline: str, source: str | None = None) -> dict[str, Any]:
        """Return the JSON-safe description of one pipeline (what its hash covers) and,
        with ``source``, of the source plugin that loads the scene (its state is the
        pipeline's input). The stages' part is made once per pipeline: planning asks
        for it per scene."""
        if pipeline not in self._stages:
            self._stages[pipeline] = [r.describe() for r in self.pipelines.get(pipeline, ())]
        out: dict[str, Any] = {"pipeline": pipeline, "stages": self._stages[pipeline]}
        if source is not None:
            plugin = sources().get(source)
            out["source"] = {"name": source, "version": plugin.version if plugin else None}
        return out

    def pipeline_hash(self, pipeline: str, source: str | None = None) -> str:
        """Return a 16-hex-digit hash of the pipeline's plugins, versions and parameters
        (and of the scene's source plugin and version, with ``source``)."""
        text = json.dumps(self.describe(pipeline, source), sort_keys=True, default=str)
        return hashlib.blake2b(text.encode(), digest_size=8).hexdigest()

    def enabled_sources(self) -> dict[str, Any]:
        """Return the installed source plugins this configuration enables, by name."""
        return {n: s for n, s in sources().items() if n in self.source_names}

    def to_json(self) -> str:
        return json.dumps({p: self.describe(p) for p in self.pipelines}, sort_keys=True, default=str)


def load_config(path: str | Path | None) -> PipelineConfig:
    """Read and resolve a TOML configuration (``None``: all defaults)."""
    raw: dict[str, Any] = {}
    if path is not None:
        p = Path(path)
        try:
            raw = tomllib.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"{p}: configuration file not found") from None
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
            raise ConfigError(f"{p}: not valid TOML: {e}") from None
    return resolve(raw)


def resolve(raw: dict[str, Any]) -> PipelineConfig:
    """Resolve a configuration mapping (the parsed TOML) against installed plugins."""
    raw = dict(raw)
    src_table = raw.pop("sources", {})
    all_sources = sources()
    enabled = tuple(src_table.get("enabled", [n for n, s in all_sources.items() if s.enabled_by_default]))
    for name in enabled:
        if name not in all_sources:
            raise ConfigError(f"[sources] unknown source plugin {name!r}; valid: {', '.join(all_sources)}")
    for key in raw:
        if key not in PIPELINES:
            raise ConfigError(f"unknown pipeline [{key}]; valid: {', '.join(PIPELINES)}, sources")
    installed = stages()
    defaults = builtin_defaults()
    pipelines: dict[str, tuple[ResolvedStage, ...]] = {}
    missing: list[str] = []
    for pipeline, slots in PIPELINES.items():
        table = raw.get(pipeline, {})
        for key in table:
            if key not in slots:
                raise ConfigError(f"[{pipeline}] unknown slot {key!r}; valid: {', '.join(slots)}")
        resolved = []
        for slot in slots:
            full = f"{pipeline}/{slot}"
            opts = dict(table.get(slot, {}))
            name = opts.pop("plugin", defaults.get(full))
            candidates = stages_for(full)
            if name not in installed or installed[name].slot != full:
                if "plugin" not in table.get(slot, {}) and not candidates:
                    missing.append(full)
                    continue
                raise ConfigError(
                    f"[{pipeline}.{slot}] unknown plugin {name!r}; valid: {', '.join(candidates) or '(none installed)'}"
                )
            stage = installed[name]
            resolved.append(ResolvedStage(full, stage, make_params(stage, opts)))
        if len(resolved) == len(slots):
            check_contract(pipeline, (r.stage for r in resolved))
            pipelines[pipeline] = tuple(resolved)
    return PipelineConfig(pipelines, enabled, tuple(missing))
