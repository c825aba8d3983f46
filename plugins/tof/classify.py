"""``tof/classify``: the false-candidate test and the choice among feature sizes.

A candidate is a boulder when its mean score (at the feature size it was found at)
exceeds ``sigma_factor`` standard deviations of the whole pile's scores at that size
(McKinnon & Marshall), and ``min_mean_score`` when that optional hard cutoff is set.
Accepted candidates claim their points, larger feature sizes first; a candidate
mostly (``max_overlap``) on already claimed points is the same boulder again.

Beyond the paper (which names intensity as future work), off by default: with
``intensity_test`` a candidate whose median reflectivity — intensity x range^2 /
cos(incidence), correcting the TOF amplitude for distance and angle — is under
``min_reflectivity_ratio`` x the pile's median is rejected: a dirt mound can be
boulder-shaped, but it reflects far less than broken rock.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from rockcat.plugin import Stage


@dataclass(frozen=True)
class ClassifyParams:
    """False-candidate test (McKinnon & Marshall) and the optional intensity test (ours)."""

    sigma_factor: float = field(default=1.0, metadata={"help": "mean score must exceed this x pile score std"})
    min_mean_score: float | None = field(default=None, metadata={"help": "optional hard cutoff on the mean score"})
    max_overlap: float = field(default=0.5, metadata={"help": "share of claimed points making a duplicate"})
    intensity_test: bool = field(default=False, metadata={"help": "reject low-reflectivity (dirt) candidates"})
    min_reflectivity_ratio: float = field(default=0.5, metadata={"help": "median reflectivity / pile median at least"})


def reflectivity(pts: np.ndarray, nrm: np.ndarray, intensity: np.ndarray) -> np.ndarray:
    """Return intensity corrected for range and incidence: I r^2 / max(cos i, 0.2)."""
    r = np.linalg.norm(pts, axis=1)
    cosi = np.abs(np.einsum("ij,ij->i", nrm, -pts)) / np.maximum(r, 1e-9)
    return intensity * r * r / np.maximum(cosi, 0.2)


def run(state: xr.Dataset, p: ClassifyParams) -> xr.Dataset:
    n = state.sizes["coarse"]
    sizes = list(state["size"].values)
    refl = None
    if p.intensity_test:
        refl = reflectivity(state["cxyz"].values.astype(float), state["cnormal"].values.astype(float),
                            state["cintensity"].values.astype(float))
        pile_refl = float(np.median(refl))
    cands = []
    for k in range(state.sizes.get("cand", 0)):
        size = float(state["cand_size"].values[k])
        si = sizes.index(size)
        members = state["cand_points"].values[k]
        mean_score = float(state["score"].values[si][members].mean())
        ok = mean_score > p.sigma_factor * float(state["pile_score_std"].values[si])
        if p.min_mean_score is not None:
            ok &= mean_score >= p.min_mean_score
        if ok and refl is not None:
            ok &= float(np.median(refl[members])) >= p.min_reflectivity_ratio * pile_refl
        if ok:
            cands.append((-size, -mean_score, k, members, mean_score, size))
    cands.sort(key=lambda c: (c[0], c[1]))
    label = np.zeros(n, np.int32)
    sizes_out, scores_out = [], []
    for _, _, _, members, mean_score, size in cands:
        taken = label[members] > 0
        if taken.mean() > p.max_overlap:
            continue
        sizes_out.append(size)
        scores_out.append(mean_score)
        label[members[~taken]] = len(sizes_out)
    return state.assign(
        boulder=(("coarse",), label, {"description": "boulder label per coarse point (0 none)"}),
        boulder_size=(("boulder",), np.asarray(sizes_out, float)),
        boulder_score=(("boulder",), np.asarray(scores_out, float)),
    )


STAGE = Stage(name="mm-classify", slot="tof/classify", version="1.0", params=ClassifyParams, run=run,
              doc="false-candidate test (mean score > 1 sigma of the pile), sizes largest first, optional intensity test")
