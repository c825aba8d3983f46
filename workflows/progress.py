"""A live progress bar for ``rockcat run``: done, failed, skipped, rate, ETA."""

from __future__ import annotations

import sys

from rockcat.process import SceneOutcome


class ProgressReporter:
    """Context manager drawing a rich progress bar on stderr (a no-op when disabled
    or when stderr is not a terminal and ``force`` is off)."""

    def __init__(self, total: int, skipped: int, enabled: bool = True):
        self.total, self.skipped, self.enabled = total, skipped, enabled
        self.ok = self.failed = 0
        self._progress = None

    def __enter__(self) -> "ProgressReporter":
        if self.enabled:
            from rich.console import Console
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeElapsedColumn, TimeRemainingColumn)

            self._progress = Progress(
                TextColumn("[bold]scenes"), BarColumn(), MofNCompleteColumn(),
                TextColumn("ok {task.fields[ok]} failed {task.fields[failed]} skipped {task.fields[skipped]}"),
                TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                console=Console(file=sys.stderr), transient=False,
            )
            self._progress.start()
            self._task = self._progress.add_task("run", total=self.total, ok=0, failed=0,
                                                 skipped=self.skipped, rate="")
        return self

    def update(self, outcome: SceneOutcome) -> None:
        if outcome.status == "ok":
            self.ok += 1
        else:
            self.failed += 1
        if self._progress is not None:
            t = self._progress.tasks[0]
            rate = f"{(self.ok + self.failed) / t.elapsed:.2f} scenes/s" if t.elapsed else ""
            self._progress.update(self._task, advance=1, ok=self.ok, failed=self.failed, rate=rate)

    def __exit__(self, *exc) -> None:
        if self._progress is not None:
            self._progress.stop()
