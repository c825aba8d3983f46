"""Error types shown to users as one line."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Callable, TypeVar

T = TypeVar("T")

#: What parsing a hostile or broken file can raise besides InputError and OSError.
MALFORMED = (ValueError, TypeError, KeyError, AttributeError, IndexError, OverflowError)


class RockcatError(Exception):
    """Base class of every error rockcat reports to a user."""


class InfrastructureError(RockcatError):
    """What a run needs around it (a Prefect API, a Dask cluster) could not be had; the
    command exits 3, as a run that could not do its job."""

    exit_code = 3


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


def input_errors_only(what: str) -> Callable[[Callable[..., T]], Callable[..., T]]:
    """Decorate a source's ``load(scene)`` so that anything a malformed file makes the
    parser raise becomes an :class:`InputError` naming the scene's primary file."""

    def wrap(load: Callable[..., T]) -> Callable[..., T]:
        @functools.wraps(load)
        def guarded(scene, *args, **kwargs):
            try:
                return load(scene, *args, **kwargs)
            except MALFORMED as e:
                raise InputError(scene.path(0), f"malformed {what} ({type(e).__name__}: {e})"[:500]) from None

        return guarded

    return wrap
