"""Size-frequency analysis: golden tests against the Golombek-Rapp model."""

import numpy as np
import pytest

from rockcat.catalog.sfd import compute, model_fraction, q_of_k


def sample_golombek(k: float, area: float, d_min: float, d_max: float, seed: int) -> np.ndarray:
    """Diameters whose cumulative fractional area follows k exp(-q D): number density
    n(D) = (4 k q / pi) exp(-q D) / D^2 per m^2 per metre of D."""
    q = q_of_k(k)
    grid = np.linspace(d_min, d_max, 20001)
    dens = 4 * k * q / np.pi * np.exp(-q * grid) / grid**2
    cdf = np.concatenate([[0], np.cumsum((dens[1:] + dens[:-1]) / 2 * np.diff(grid))])
    rng = np.random.default_rng(seed)
    count = rng.poisson(cdf[-1] * area)
    return np.interp(rng.random(count) * cdf[-1], cdf, grid)


@pytest.mark.parametrize("k", [0.05, 0.10, 0.20])
def test_sampled_model_gives_k_back_within_5_percent(k):
    # 20,000 m^2: the fractional area is dominated by the few large rocks, and smaller
    # samples scatter by a few per cent from sampling noise alone
    d = sample_golombek(k, area=20000.0, d_min=0.1, d_max=5.0, seed=int(k * 100))
    sfd = compute(d, 20000.0, d_min=0.1, d_max=1.0)
    assert abs(sfd.k - k) / k < 0.05


def test_cumulative_curves_by_hand():
    d = np.array([1.0, 0.5, 0.5, 0.2])
    sfd = compute(d, 10.0, d_min=0.1)
    assert np.allclose(sfd.diameters_m, [1.0, 0.5, 0.5, 0.2])
    assert np.allclose(sfd.cum_number_per_m2, [0.1, 0.2, 0.3, 0.4])
    a = np.pi / 4 * np.array([1.0, 0.25, 0.25, 0.04]) / 10
    assert np.allclose(sfd.cum_fractional_area, np.cumsum(a))
    assert model_fraction(0.0, 0.1) == pytest.approx(0.1)


def test_curve_at_log_spaced_diameters_matches_the_exact_counts():
    rng = np.random.default_rng(5)
    d = 0.05 + rng.exponential(0.2, 5000)
    sfd = compute(d, 100.0, d_min=0.1)
    grid, n, f = sfd.curve(50)
    for g, nn, ff in zip(grid, n, f):
        sel = d >= g
        assert nn == pytest.approx(sel.sum() / 100.0)
        assert ff == pytest.approx((np.pi * d[sel] ** 2 / 4).sum() / 100.0)


def test_the_model_number_is_the_fractional_area_model_counted_in_rocks():
    from rockcat.catalog.sfd import model_number

    k = 0.1
    d = sample_golombek(k, area=20000.0, d_min=0.1, d_max=5.0, seed=3)
    for dd in (0.15, 0.3, 0.6):  # the sample's count >= D agrees with N_k(D) (minus rocks over 5 m: none)
        expect = (model_number(dd, k) - model_number(5.0, k)) * 20000.0
        assert abs((d >= dd).sum() - expect) < 4 * np.sqrt(expect)
    x = np.geomspace(0.05, 2.0, 1000)  # -dN/dD * pi D^2 / 4 == -dF/dD
    dn = -np.gradient(model_number(x, k), x)[1:-1]
    df = -np.gradient(model_fraction(x, k), x)[1:-1]
    assert np.allclose(dn * np.pi * x[1:-1] ** 2 / 4, df, rtol=0.01)


def test_csv_holds_the_figure_numbers_errors_and_the_model_family(tmp_path):
    import csv

    from rockcat.catalog.sfd import MODEL_FAMILY_K
    from rockcat.catalog.sfd_plot import caption, plot

    d = sample_golombek(0.05, area=2000.0, d_min=0.1, d_max=3.0, seed=4)
    sfd = compute(d, 2000.0, d_min=0.2, completeness=0.15)
    rows = list(csv.DictReader(open(sfd.write_csv(tmp_path / "s.csv", points=30))))
    assert len(rows) == 30
    for k in MODEL_FAMILY_K:
        assert f"k{k:g}_cum_number_per_m2" in rows[0] and f"k{k:g}_fractional_area" in rows[0]
    r = rows[0]
    count = float(r["count"])
    assert float(r["cum_number_per_m2"]) == pytest.approx(count / 2000.0)
    assert float(r["cum_number_err_per_m2"]) == pytest.approx(np.sqrt(count) / 2000.0)
    assert float(r["cum_fractional_area_err"]) == pytest.approx(float(r["cum_fractional_area"]) / np.sqrt(count))
    text = caption(sfd)
    assert f"{d.size} rocks over 2,000.0 m" in text and "fitted over 0.2-" in text and "complete above ~0.15 m" in text
    png = plot(sfd, tmp_path / "s.png")
    assert png.stat().st_size > 20_000
