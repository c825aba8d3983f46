"""Size-frequency analysis: cumulative number and fractional area against diameter,
and the Golombek & Rapp (1997) model fit.

For rocks of diameter D_i (``diameter_m``) over a total imaged area A (the scenes'
``imaged_area_m2``, overlapping ground of one site counted once — and each rock once —
as ``rockcat.catalog.unique`` describes):

* cumulative number per m^2:      N(D) = #{D_i >= D} / A
* cumulative fractional area:     F(D) = sum_{D_i >= D} (pi D_i^2 / 4) / A

The model F_k(D) = k exp(-q(k) D) with q(k) = 1.79 + 0.152 / k is fitted for the rock
abundance k by least squares on log F over the diameters in [d_min, d_max] (the range
where the catalogue is complete), by a golden-section search over log k. The model's cumulative number follows from it:
rocks of diameter x cover n(x) pi x^2 / 4 dx = -dF, so N_k(D) = int_D^inf 4 k q
exp(-q x) / (pi x^2) dx (``model_number``).

Counts are Poisson: N(D) carries sqrt(count) / A, F(D) about F / sqrt(count). The fit
starts, unless told otherwise, at the completeness limit (``completeness_m``): the
smallest diameter spanning ``COMPLETE_PX`` pixels at the range within which 95 % of the
imaged ground lies, and at least ``FIT_FLOOR_M``. Rocks the physical-sense check flagged
(``rockcat.catalog.quality``) are left out unless asked for.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


def golden_min(f, lo: float, hi: float, tol: float = 1e-7) -> float:
    """Return the minimiser of a unimodal ``f`` on [lo, hi] (golden-section search)."""
    g = (np.sqrt(5.0) - 1) / 2
    a, b = lo, hi
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    while b - a > tol:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    return (a + b) / 2


def q_of_k(k: float) -> float:
    """Golombek-Rapp exponent q(k) = 1.79 + 0.152 / k (per metre)."""
    return 1.79 + 0.152 / k


def model_fraction(d: np.ndarray, k: float) -> np.ndarray:
    """Return F_k(D) = k exp(-q(k) D), the cumulative fractional area."""
    return k * np.exp(-q_of_k(k) * np.asarray(d, float))


#: the abundances of the Golombek-Rapp family drawn for reference (Golombek et al. 2003)
MODEL_FAMILY_K = (0.02, 0.05, 0.1, 0.2, 0.3)
#: a rock this many pixels across is reliably segmented (its footprint exceeds the
#: 50-px minimum mean-shift region of Di et al. even seen obliquely)
COMPLETE_PX = 10
#: the fit never starts below this diameter (m): the model is fitted to rocks, not cobbles
FIT_FLOOR_M = 0.1


def model_number(d: np.ndarray, k: float) -> np.ndarray:
    """Return N_k(D), the model's cumulative number of rocks >= D per m^2 (D > 0, m),
    integrated numerically from the fractional-area model."""
    q = q_of_k(k)
    grid = np.geomspace(1e-4, 60.0 / q, 4000)  # exp(-60) is nothing
    dens = 4 * k * q * np.exp(-q * grid) / (np.pi * grid**2)
    tail = np.concatenate([np.cumsum(((dens[1:] + dens[:-1]) / 2 * np.diff(grid))[::-1])[::-1], [0.0]])
    return np.exp(np.interp(np.log(np.asarray(d, float)), np.log(grid), np.log(tail + 1e-300)))


def completeness_m(ifov_rad: float, range_95_m: float, pixels: int = COMPLETE_PX) -> float:
    """Return the smallest diameter (m) that spans ``pixels`` pixels of angular size
    ``ifov_rad`` at ``range_95_m``."""
    return float(pixels * ifov_rad * range_95_m)


@dataclass
class SFD:
    """A size-frequency distribution and its model fit."""

    diameters_m: np.ndarray  # sorted descending
    area_m2: float
    cum_number_per_m2: np.ndarray
    cum_fractional_area: np.ndarray
    k: float | None
    d_min: float
    d_max: float
    completeness_m: float | None = None  # smallest diameter reliably detected over the area (m)

    def curve(self, points: int = 200) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return (D, N(>=D) per m^2, F(>=D)) at ``points`` log-spaced diameters between
        the smallest and largest rock (the usual presentation of an SFD)."""
        if self.diameters_m.size == 0:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        d_asc = self.diameters_m[::-1]
        grid = np.geomspace(d_asc[0], d_asc[-1], points) if d_asc[-1] > d_asc[0] else d_asc[:1]
        # rocks >= D: count from the descending arrays
        idx = d_asc.size - np.searchsorted(d_asc, grid, side="left")
        n = idx / self.area_m2
        f = np.where(idx > 0, self.cum_fractional_area[np.maximum(idx - 1, 0)], 0.0)
        return grid, n, f

    def columns(self, points: int = 200) -> dict[str, np.ndarray]:
        """Return the figure's numbers at ``points`` log-spaced diameters, by column:
        diameter (m), rocks >= D, N(D) per m^2 and its Poisson error, F(D) and its
        error, the fitted model's N and F, and N and F of every ``MODEL_FAMILY_K``."""
        d, n, f = self.curve(points)
        count = np.rint(n * self.area_m2)
        with np.errstate(divide="ignore", invalid="ignore"):
            f_err = np.where(count > 0, f / np.sqrt(count), 0.0)
        none = np.full(d.shape, np.nan)
        cols = {"diameter_m": d, "count": count, "cum_number_per_m2": n,
                "cum_number_err_per_m2": np.sqrt(count) / self.area_m2,
                "cum_fractional_area": f, "cum_fractional_area_err": f_err,
                "model_cum_number_per_m2": model_number(d, self.k) if self.k and d.size else none,
                "model_fractional_area": model_fraction(d, self.k) if self.k else none}
        for k in MODEL_FAMILY_K:
            cols[f"k{k:g}_cum_number_per_m2"] = model_number(d, k) if d.size else none
            cols[f"k{k:g}_fractional_area"] = model_fraction(d, k)
        return cols

    def write_csv(self, path: Path, points: int = 200) -> Path:
        """Write ``columns`` as CSV (header line, one row per diameter) to ``path`` and
        return it; without pandas, whose import would double the start-up of
        ``rockcat sfd``."""
        cols = self.columns(points)
        np.savetxt(path, np.column_stack(list(cols.values())), delimiter=",", fmt="%.17g", comments="",
                   header=",".join(cols))
        return path

    def table(self, points: int = 200):
        """Return ``columns`` as a pandas DataFrame."""
        import pandas as pd

        return pd.DataFrame(self.columns(points))


def compute(diameters: np.ndarray, area_m2: float, d_min: float = FIT_FLOOR_M, d_max: float | None = None,
            completeness: float | None = None) -> SFD:
    """Return the SFD of ``diameters`` (m) over ``area_m2`` and k fitted over
    [``d_min``, ``d_max``] m (``d_max`` default: the largest rock)."""
    d = np.sort(np.asarray(diameters, float)[np.isfinite(diameters) & (np.asarray(diameters) > 0)])[::-1]
    if area_m2 <= 0:
        raise ValueError("imaged area must be positive")
    n = np.arange(1, d.size + 1) / area_m2
    frac = np.cumsum(np.pi * d * d / 4) / area_m2
    d_max = float(d_max if d_max is not None else (d.max() if d.size else d_min))
    sel = (d >= d_min) & (d <= d_max)
    k = None
    if sel.sum() >= 5:
        x, y = d[sel], np.log(frac[sel])

        def cost(logk):
            kk = np.exp(logk)
            return float(np.sum((y - (np.log(kk) - q_of_k(kk) * x)) ** 2))

        k = float(np.exp(golden_min(cost, np.log(1e-4), np.log(0.9))))
    return SFD(d, float(area_m2), n, frac, k, d_min, d_max, completeness)


@dataclass
class CatalogSFD(SFD):
    """An SFD drawn from a catalogue, with what went into it."""

    duplicates: int = 0  # rocks left out as another scene's observation of the same rock
    summed_area_m2: float = 0.0  # the plain sum of the scenes' imaged areas (within the range window)
    area_filtered: bool = False  # the condition selected the scenes of the area too
    range_window_m: tuple[float, float | None] | None = None  # [min, max) range from the camera, when limited
    no_range_bands: int = 0  # scenes left out of a range window: catalogued without area by range
    flagged: int = 0  # rocks left out because the physical-sense check flagged them
    where: str | None = None  # the SQL condition the rocks (and maybe the area) were selected by


def from_catalog(catalog: str | Path, where: str | None = None, d_min: float | None = None,
                 d_max: float | None = None, dedupe: bool = True,
                 match: "MatchParams | None" = None, min_range_m: float = 0.0,
                 max_range_m: float | None = None, all_rocks: bool = False) -> CatalogSFD:
    """Compute the SFD of the catalogue's rocks (optionally filtered by a SQL condition
    on ``rocks``) over the imaged area of the ok scenes that have one; only those
    scenes' rocks count (a TOF boulder, an image-only rock have no area to be over).

    A condition on scene-level columns only (``sol``, ``site``, ``mission``, ...: columns
    of ``scenes`` too) selects the scenes of the area as well; a condition naming rock
    columns (``range_m``, ``method``, ...) leaves the area that of every scene
    (``area_filtered`` False). ``min_range_m`` / ``max_range_m`` (whole multiples of
    ``RANGE_BAND_M``, 1 m) keep both to a window of range from the camera: rocks with
    ``range_m`` in [min, max) over the ground imaged at those ranges; scenes catalogued
    without area by range (before schema 4) are then left out (``no_range_bands``).
    With ``dedupe`` (the default) a rock seen in several scenes of one site counts once
    and overlapping ground once (``rockcat.catalog.unique``). Rocks whose ``quality``
    flags a contradiction are left out (``flagged`` counts them) unless ``all_rocks``.
    The fit runs from ``d_min`` (default: the completeness limit, at least
    ``FIT_FLOOR_M``) to ``d_max`` (default: the largest rock)."""
    from rockcat.catalog.coverage import RANGE_BAND_M, scene_areas
    from rockcat.errors import RockcatError

    window = _Window.of(min_range_m, max_range_m, RANGE_BAND_M)
    rocks, scenes, filtered, unbanded, flagged = _read(catalog, where, dedupe, window, all_rocks)
    by_range = scenes.column("area_by_range_m2").to_pylist() if window.bands else None
    summed = float(scene_areas(_floats(scenes.column("imaged_area_m2")), by_range, window.bands).sum())
    if not summed:
        within = f" within {window_text(min_range_m, max_range_m)} of the camera" if window.bands else ""
        raise RockcatError(f"{catalog}: no scene with an imaged area{within} (image-only and TOF scenes have none"
                           + (f"; {unbanded} scenes were catalogued without area by range: reprocess them "
                              "with --force" if unbanded else "") + ")")
    d = _floats(rocks.column("diameter_m"))  # null-free: the query wants a diameter
    dups = 0
    area = summed
    if dedupe:  # numba and pandas: imported only here, so a plain SFD starts quickly
        from rockcat.catalog.unique import MatchParams, claims, union_area

        site, scene, usable = _codes(rocks)
        f = lambda name: _floats(rocks.column(name))  # noqa: E731
        owner = claims(site, scene, f("site_x_m"), f("site_y_m"), d, f("range_m"), usable, match or MatchParams())
        dups = int((owner >= 0).sum())
        d = d[owner < 0]
        area = union_area(scenes.to_pandas(), window.bands)
    complete = _completeness(rocks, scenes, window)
    if d_min is None:
        d_min = max(FIT_FLOOR_M, complete or 0.0)
    base = compute(d, area, d_min, d_max, complete)
    return CatalogSFD(**vars(base), duplicates=dups, summed_area_m2=summed, area_filtered=filtered,
                      range_window_m=(float(min_range_m), max_range_m) if window.bands else None,
                      no_range_bands=unbanded, flagged=flagged, where=where)


def _completeness(rocks, scenes, window: "_Window") -> float | None:
    """Return the completeness limit (m) of an SFD's rocks and area scenes (Arrow
    tables): ``COMPLETE_PX`` pixels of the rocks' median angular pixel size at the range
    within which 95 % of the imaged ground lies (from the scenes' area by range; the
    rocks' 95th-percentile range where no scene has it). None without pixel scales."""
    scale, rng = _floats(rocks.column("pixel_scale_m")), _floats(rocks.column("range_m"))
    ok = np.isfinite(scale) & np.isfinite(rng) & (rng > 0)
    if not ok.any():
        return None
    ifov = float(np.median(scale[ok] / rng[ok]))
    bands = [b for b in scenes.column("area_by_range_m2").to_pylist() if b]
    if bands:
        total = np.zeros(max(len(b) for b in bands))
        for b in bands:
            total[: len(b)] += np.nan_to_num(np.asarray(b, float))
        if window.bands:
            total[: window.bands[0]] = 0.0
            total[window.bands[1]:] = 0.0
        if total.sum() > 0:
            from rockcat.catalog.coverage import RANGE_BAND_M

            band = int(np.searchsorted(np.cumsum(total) / total.sum(), 0.95))
            return completeness_m(ifov, (band + 1) * RANGE_BAND_M)
    return completeness_m(ifov, float(np.percentile(rng[ok], 95)))


def window_text(lo: float, hi: float | None) -> str:
    """Return a range window [lo, hi) m as text ("0-10 m", "beyond 10 m")."""
    return f"{lo:g}-{hi:g} m" if hi is not None else f"beyond {lo:g} m"


@dataclass(frozen=True)
class _Window:
    """A window [lo, hi) m of range from the camera, as range bands [first, end) (None:
    every range)."""

    lo: float
    hi: float | None
    bands: tuple[int, int] | None

    @classmethod
    def of(cls, lo: float, hi: float | None, band_m: float) -> "_Window":
        """Return the window; raise ``RockcatError`` for one that is not whole bands."""
        from rockcat.errors import RockcatError

        if not lo and hi is None:
            return cls(lo, hi, None)
        edges = [lo] + ([hi] if hi is not None else [])
        if any(v < 0 or abs(v / band_m - round(v / band_m)) > 1e-9 for v in edges) or (hi is not None and hi <= lo):
            raise RockcatError(f"range window {window_text(lo, hi)}: the area is stored per {band_m:g} m band of "
                               f"range, so give whole multiples of {band_m:g} m, minimum under maximum")
        return cls(lo, hi, (int(round(lo / band_m)), int(round(hi / band_m)) if hi is not None else 1 << 30))

    def rock_condition(self) -> str:
        """Return the SQL condition on ``rocks.range_m`` ("" for every range)."""
        if not self.bands:
            return ""
        return f" AND range_m >= {float(self.lo)!r}" + (f" AND range_m < {float(self.hi)!r}" if self.hi is not None else "")


def _read(catalog: str | Path, where: str | None, dedupe: bool, window: _Window, all_rocks: bool):
    """Return the rocks and area scenes (Arrow tables) an SFD needs, whether the
    condition selected the area's scenes too, how many scenes a range window left out
    for want of area by range, and how many rocks the quality check left out."""
    import duckdb

    from rockcat.catalog.query import connect, expression
    from rockcat.errors import RockcatError

    cover = ["area_by_range_m2"] + (["coverage_cell_m", "coverage_starts", "coverage_lengths"] if dedupe else [])
    if window.bands and dedupe:
        cover += ["coverage_bands"]
    ok = "status = 'ok' AND imaged_area_m2 IS NOT NULL"
    area_cols = ", ".join(["scene_id", "mission", "site", "site_frame", "imaged_area_m2"] + cover)
    cols = "diameter_m, range_m, pixel_scale_m" + (", scene_id, mission, site, site_frame, site_x_m, site_y_m"
                                                   if dedupe else "")
    rock_cond = "diameter_m IS NOT NULL" + window.rock_condition()
    good = "quality IS NULL OR quality = 'ok'"
    cond = expression(where) if where else None
    con = connect(catalog)
    try:
        ok_scenes = con.table("scenes").filter(ok)
        area = ok_scenes.filter("area_by_range_m2 IS NOT NULL") if window.bands else ok_scenes
        filtered = False
        if cond is not None:
            try:
                area = area.filter(cond)
                area.limit(1).fetchall()
                filtered = True
            except duckdb.BinderException:  # the condition names rock columns
                area = ok_scenes.filter("area_by_range_m2 IS NOT NULL") if window.bands else ok_scenes
            except duckdb.Error as e:
                raise RockcatError(f"{catalog}: the condition {where!r} is not SQL DuckDB reads: "
                                   f"{' '.join(str(e).split())}") from None
        scenes = area.project(area_cols).to_arrow_table()
        con.register("_area", scenes)
        rel = con.table("rocks").filter(rock_cond)
        try:
            if cond is not None:
                rel = rel.filter(cond)
            rel = rel.filter("scene_id IN (SELECT scene_id FROM _area)")
            flagged = 0 if all_rocks else int(rel.filter(f"NOT ({good})").aggregate("count(*)").fetchall()[0][0])
            rocks = (rel if all_rocks else rel.filter(good)).project(cols).to_arrow_table()
        except duckdb.Error as e:
            raise RockcatError(f"{catalog}: the condition {where!r} does not apply to rocks: "
                               f"{' '.join(str(e).split())}") from None
        unbanded = 0
        if window.bands:
            rest = ok_scenes.filter("area_by_range_m2 IS NULL")
            if filtered:
                rest = rest.filter(cond)
            unbanded = int(rest.aggregate("count(*)").fetchall()[0][0])
    finally:
        con.close()
    return rocks, scenes, filtered, unbanded, flagged


def _floats(column) -> np.ndarray:
    """Return an Arrow column as float64 numpy, nulls as NaN. Read from the Arrow
    buffer: pyarrow's ``to_numpy`` imports pandas, 0.5 s of a plain ``rockcat sfd``."""
    import pyarrow as pa

    a = column.cast(pa.float64()).combine_chunks()
    if len(a) == 0:
        return np.zeros(0)
    values = np.frombuffer(a.buffers()[1], np.float64, count=len(a), offset=a.offset * 8)
    if not a.null_count:
        return values
    valid = np.unpackbits(np.frombuffer(a.buffers()[0], np.uint8), bitorder="little")[a.offset:a.offset + len(a)]
    return np.where(valid.astype(bool), values, np.nan)


def _codes(rocks) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return integer codes of each rock's site group (``mission``, ``site``,
    ``site_frame``) and scene, and whether it has a site index and frame, from an Arrow
    table of rocks."""
    import pyarrow.compute as pc

    def code(name: str) -> tuple[np.ndarray, int]:
        enc = pc.dictionary_encode(rocks.column(name).combine_chunks())
        return pc.fill_null(enc.indices, -1).to_numpy().astype(np.int64) + 1, len(enc.dictionary) + 1

    (m, _), (s, ns), (f, nf) = code("mission"), code("site"), code("site_frame")
    usable = (s > 0) & (f > 0)
    return (m * ns + s) * nf + f, code("scene_id")[0], usable
