"""Size-frequency analysis: cumulative number and fractional area against diameter,
and the Golombek & Rapp (1997) model fit.

For rocks of diameter D_i (``diameter_m``) over a total imaged area A (the scenes'
``imaged_area_m2``, overlapping ground of one site counted once — and each rock once —
as ``rockcat.catalog.unique`` describes):

* cumulative number per m^2:      N(D) = #{D_i >= D} / A
* cumulative fractional area:     F(D) = sum_{D_i >= D} (pi D_i^2 / 4) / A

The model F_k(D) = k exp(-q(k) D) with q(k) = 1.79 + 0.152 / k is fitted for the rock
abundance k by least squares on log F over the diameters in [d_min, d_max] (the range
where the catalogue is complete), by a golden-section search over log k.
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

    def write_csv(self, path: Path, points: int = 200) -> Path:
        """Write ``table``'s columns as CSV (header line, one row per diameter) to
        ``path`` and return it; without pandas, whose import would double the start-up
        of ``rockcat sfd``."""
        d, n, f = self.curve(points)
        model = model_fraction(d, self.k) if self.k else np.full(d.shape, np.nan)
        np.savetxt(path, np.column_stack([d, n, f, model]), delimiter=",", fmt="%.17g", comments="",
                   header="diameter_m,cum_number_per_m2,cum_fractional_area,model_fractional_area")
        return path

    def table(self, points: int = 200):
        """Return a pandas DataFrame at log-spaced diameters: diameter, cumulative number
        per m^2, cumulative fractional area, and the fitted model's fraction."""
        import pandas as pd

        d, n, f = self.curve(points)
        return pd.DataFrame({
            "diameter_m": d,
            "cum_number_per_m2": n,
            "cum_fractional_area": f,
            "model_fractional_area": model_fraction(d, self.k) if self.k else np.nan,
        })


def compute(diameters: np.ndarray, area_m2: float, d_min: float = 0.1, d_max: float | None = None) -> SFD:
    """Return the SFD of ``diameters`` (m) over ``area_m2`` and the fitted k."""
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
    return SFD(d, float(area_m2), n, frac, k, d_min, d_max)


@dataclass
class CatalogSFD(SFD):
    """An SFD drawn from a catalogue, with what went into it."""

    duplicates: int = 0  # rocks left out as another scene's observation of the same rock
    summed_area_m2: float = 0.0  # the plain sum of the scenes' imaged areas (within the range window)
    area_filtered: bool = False  # the condition selected the scenes of the area too
    range_window_m: tuple[float, float | None] | None = None  # [min, max) range from the camera, when limited
    no_range_bands: int = 0  # scenes left out of a range window: catalogued without area by range


def from_catalog(catalog: str | Path, where: str | None = None, d_min: float = 0.1,
                 d_max: float | None = None, dedupe: bool = True,
                 match: "MatchParams | None" = None, min_range_m: float = 0.0,
                 max_range_m: float | None = None) -> CatalogSFD:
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
    and overlapping ground once (``rockcat.catalog.unique``)."""
    from rockcat.catalog.coverage import RANGE_BAND_M, scene_areas
    from rockcat.errors import RockcatError

    window = _Window.of(min_range_m, max_range_m, RANGE_BAND_M)
    rocks, scenes, filtered, unbanded = _read(catalog, where, dedupe, window)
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
    base = compute(d, area, d_min, d_max)
    return CatalogSFD(**vars(base), duplicates=dups, summed_area_m2=summed, area_filtered=filtered,
                      range_window_m=(float(min_range_m), max_range_m) if window.bands else None,
                      no_range_bands=unbanded)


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


def _read(catalog: str | Path, where: str | None, dedupe: bool, window: _Window):
    """Return the rocks and area scenes (Arrow tables) an SFD needs, whether the
    condition selected the area's scenes too, and how many scenes a range window left
    out for want of area by range."""
    import duckdb

    from rockcat.catalog.query import connect, expression
    from rockcat.errors import RockcatError

    cover = ["coverage_cell_m", "coverage_starts", "coverage_lengths"] if dedupe else []
    if window.bands:
        cover += ["area_by_range_m2"] + (["coverage_bands"] if dedupe else [])
    ok = "status = 'ok' AND imaged_area_m2 IS NOT NULL"
    area_cols = ", ".join(["scene_id", "mission", "site", "site_frame", "imaged_area_m2"] + cover)
    cols = "diameter_m, scene_id, mission, site, site_frame, site_x_m, site_y_m, range_m" if dedupe else "diameter_m"
    rock_cond = "diameter_m IS NOT NULL" + window.rock_condition()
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
            rocks = rel.filter("scene_id IN (SELECT scene_id FROM _area)").project(cols).to_arrow_table()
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
    return rocks, scenes, filtered, unbanded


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


def plot(sfd: SFD, out: Path) -> Path:
    """Write the log-log plot (cumulative number per m^2, cumulative fractional area
    with the fitted model) as PNG."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter, NullFormatter

    fig = Figure(figsize=(11, 4.5), dpi=100)
    FigureCanvasAgg(fig)
    a1, a2 = fig.subplots(1, 2)
    d, n, f = sfd.curve(400)
    a1.loglog(d, n, ".-", ms=3)
    a1.set_xlabel("diameter D (m)")
    a1.set_ylabel("cumulative number >= D per m\u00b2")
    a2.loglog(d, f, ".-", ms=3, label="catalogue")
    if sfd.k:
        dd = np.linspace(max(sfd.d_min, 1e-3), max(sfd.diameters_m.max(), sfd.d_min * 2), 200)
        a2.loglog(dd, model_fraction(dd, sfd.k), "-", label=f"Golombek-Rapp k = {sfd.k:.3f}")
    a2.axvline(sfd.d_min, color="0.7", ls=":")
    a2.set_xlabel("diameter D (m)")
    a2.set_ylabel("cumulative fractional area >= D")
    a2.legend()
    for ax in (a1, a2):  # plain tick labels: the default 10^x ones are mathtext, 1 s of drawing
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            axis.set_minor_formatter(NullFormatter())
    fig.suptitle(f"{sfd.diameters_m.size} rocks over {sfd.area_m2:.1f} m\u00b2")
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.12, top=0.9, wspace=0.28)  # tight_layout: +0.5 s
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out
