"""The size-frequency figure, drawn as in Golombek & Rapp (1997) and Golombek et al.
(2003, 2008): cumulative number per m^2 and cumulative fractional area against
diameter on log-log axes, with Poisson error bars, the model family of
``sfd.MODEL_FAMILY_K`` drawn faintly, the fitted k bold, the fit's diameter range shaded
and the completeness limit marked, and a caption saying what went into it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rockcat.catalog.sfd import MODEL_FAMILY_K, SFD, CatalogSFD, model_fraction, model_number, window_text

ERROR_BARS = 14  # error bars drawn at this many log-spaced diameters


def caption(sfd: SFD) -> str:
    """Return the figure's caption: rocks, area, filter, range window, fit range,
    completeness, and what was left out."""
    parts = [f"{sfd.diameters_m.size} rocks over {sfd.area_m2:,.1f} m\u00b2"]
    if isinstance(sfd, CatalogSFD):
        parts.append(f"filter: {sfd.where}" if sfd.where else "all ok scenes")
        parts.append(f"range {window_text(*sfd.range_window_m)}" if sfd.range_window_m else "every range")
    parts.append(f"k = {sfd.k:.3f} fitted over {sfd.d_min:.2g}-{sfd.d_max:.2g} m" if sfd.k
                 else "no fit (under 5 rocks in range)")
    if sfd.completeness_m:
        parts.append(f"complete above ~{sfd.completeness_m:.2g} m")
    if isinstance(sfd, CatalogSFD):
        left = []
        if sfd.flagged:
            left.append(f"{sfd.flagged} flagged by the quality check")
        if sfd.duplicates:
            left.append(f"{sfd.duplicates} repeat observations")
        if left:
            parts.append("left out: " + ", ".join(left))
    return "; ".join(parts)


def _log_axis(axis) -> None:
    """Label a log axis at 1, 2 and 5 of every decade with plain numbers (never a single
    label, never mathtext, which costs a second of drawing)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}"))
    axis.set_minor_locator(LogLocator(base=10, subs=np.arange(2, 10) * 1.0))
    axis.set_minor_formatter(NullFormatter())


def plot(sfd: SFD, out: Path, title: str | None = None, dpi: int = 100) -> Path:
    """Write the two-panel SFD figure to ``out`` (PNG) and return the path."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 5.2), dpi=dpi)
    FigureCanvasAgg(fig)
    a1, a2 = fig.subplots(1, 2)
    cols = sfd.columns(400)
    d = cols["diameter_m"]
    if d.size:
        lo, hi = d[0] / 1.5, d[-1] * 1.5
        dd = np.geomspace(lo, hi, 200)
        family = f"model k = {', '.join(f'{k:g}' for k in MODEL_FAMILY_K)}"
        for i, k in enumerate(MODEL_FAMILY_K):
            a1.loglog(dd, model_number(dd, k), "-", color="0.75", lw=0.8, label=None if i else family)
            a2.loglog(dd, model_fraction(dd, k), "-", color="0.75", lw=0.8, label=None if i else family)
            a2.annotate(f"k={k:g}", (dd[0], model_fraction(dd[:1], k)[0]), fontsize=7, color="0.5",
                        xytext=(2, 2), textcoords="offset points")
        if sfd.k:
            fit = f"Golombek-Rapp fit k = {sfd.k:.3f}"
            a1.loglog(dd, model_number(dd, sfd.k), "-", color="C3", lw=2.2, label=fit)
            a2.loglog(dd, model_fraction(dd, sfd.k), "-", color="C3", lw=2.2, label=fit)
        pick = np.unique(np.linspace(0, d.size - 1, ERROR_BARS).astype(int))
        pick = pick[cols["count"][pick] > 0]
        a1.loglog(d, cols["cum_number_per_m2"], "-", color="C0", lw=1.2, label="catalogue")
        a1.errorbar(d[pick], cols["cum_number_per_m2"][pick], yerr=cols["cum_number_err_per_m2"][pick], fmt="o",
                    ms=3, color="C0", capsize=2, lw=0.8)
        a2.loglog(d, cols["cum_fractional_area"], "-", color="C0", lw=1.2, label="catalogue")
        f, fe = cols["cum_fractional_area"][pick], cols["cum_fractional_area_err"][pick]
        a2.errorbar(d[pick], f, yerr=[np.minimum(fe, f * 0.999), fe], fmt="o", ms=3, color="C0", capsize=2, lw=0.8)
        for ax in (a1, a2):
            ax.set_xlim(lo, hi)
            if sfd.k:
                ax.axvspan(sfd.d_min, sfd.d_max, color="C3", alpha=0.06, lw=0, label="fit range")
            if sfd.completeness_m:
                ax.axvline(sfd.completeness_m, color="0.3", ls="--", lw=1,
                           label=f"completeness ~{sfd.completeness_m:.2g} m")
        n = cols["cum_number_per_m2"]
        a1.set_ylim(max(n[n > 0].min() / 3, 1e-6) if (n > 0).any() else 1e-6, n.max() * 3 if n.size else 1)
        fpos = cols["cum_fractional_area"][cols["cum_fractional_area"] > 0]
        if fpos.size:
            a2.set_ylim(fpos.min() / 3, max(fpos.max(), max(MODEL_FAMILY_K)) * 1.5)
    a1.set_xlabel("diameter D (m)")
    a1.set_ylabel("cumulative number of rocks \u2265 D per m\u00b2")
    a2.set_xlabel("diameter D (m)")
    a2.set_ylabel("cumulative fractional area of rocks \u2265 D")
    for ax in (a1, a2):
        ax.grid(True, which="major", color="0.92", lw=0.6)
        _log_axis(ax.xaxis)
        _log_axis(ax.yaxis)
        ax.legend(fontsize=8, loc="lower left")
    fig.suptitle(title or "Size-frequency distribution", fontsize=12)
    fig.text(0.5, 0.015, caption(sfd), ha="center", va="bottom", fontsize=8.5, wrap=True)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.17, top=0.91, wspace=0.26)  # tight_layout: +0.5 s
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out
