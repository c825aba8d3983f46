"""Detection counts against truth: true and false positives, misses, and the relative
size errors of the matched detections; shared by the rover and TOF evaluations."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Tally:
    """Counts and relative width / height errors of one subset of detections."""

    tp: int = 0
    fp: int = 0
    fn: int = 0
    width_err: list[float] = field(default_factory=list)
    height_err: list[float] = field(default_factory=list)

    def add(self, other: "Tally") -> None:
        self.tp += other.tp
        self.fp += other.fp
        self.fn += other.fn
        self.width_err += other.width_err
        self.height_err += other.height_err

    def report(self) -> dict:
        p = self.tp / (self.tp + self.fp) if self.tp + self.fp else None
        r = self.tp / (self.tp + self.fn) if self.tp + self.fn else None
        f1 = 2 * p * r / (p + r) if p and r else (0.0 if p is not None and r is not None else None)
        med = lambda v: float(np.median(v)) if v else None  # noqa: E731
        return {"tp": self.tp, "fp": self.fp, "fn": self.fn, "precision": p, "recall": r, "f1": f1,
                "median_width_rel_err": med(self.width_err), "median_height_rel_err": med(self.height_err),
                "matched": len(self.width_err)}
