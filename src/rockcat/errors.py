"""Error types shown to users as one line."""

from __future__ import annotations

from pathlib import Path


class RockcatError(Exception):
    """Base class of every error rockcat reports to a user."""


class ConfigError(RockcatError):
    """A pipeline configuration names an unknown plugin or a bad parameter."""


class InputError(RockcatError):
    """A file in an archive cannot be used; the message names the file and the cause."""

    def __init__(self, path: str | Path, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class StageError(RockcatError):
    """A stage plugin failed on a scene; ``stage`` names the slot and plugin."""

    def __init__(self, stage: str, cause: BaseException):
        self.stage = stage
        self.cause = cause
        super().__init__(f"stage {stage}: {type(cause).__name__}: {cause}")


class CatalogLockedError(RockcatError):
    """Another run holds the catalogue lock; the message names the holder."""
