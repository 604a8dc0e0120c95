"""The KSE-map fit on synthetic sweeps with known A, B, c: values, error bars, verdicts."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from wetgas.analysis.kse_map import (
    fit_density_expansion,
    fit_map,
    map_verdicts,
    seed_means,
    verdict,
)
from wetgas.errors import ParameterError

DENS = np.geomspace(1e-3, 0.1, 6)


def truth(n, A, B, c):
    return A * np.log(1 / n) + B + c * n


def synthetic(rng, *, sigma=0.004, noise=1.0, seeds=3, eps=(0.0, 0.1), rcrit=(1.1, 1.2)):
    """A gathered-sweep look-alike: A = 0.5 + 0.1 eps, B = 0.68 - eps r, c = -0.2."""
    shape = (len(eps), len(rcrit), len(DENS), seeds)
    E, R, N, _ = np.meshgrid(eps, rcrit, DENS, np.arange(seeds), indexing="ij")
    A, B = 0.5 + 0.1 * E, 0.68 - E * R
    y = truth(N, A, B, -0.2) + noise * sigma * rng.normal(size=shape)
    dims = ("eloss_over_t", "rcrit", "density", "seed")
    full = lambda v: (dims, np.broadcast_to(v, shape).copy())
    ds = xr.Dataset({"h_per_encounter": (dims, y),
                     "h_per_encounter_error": full(sigma),
                     "theory_paper_A": full(A), "theory_paper_B": full(B - 1.2),
                     "theory_flux_A": full(0.5 + 0.05 * E), "theory_flux_B": full(B - 1.1)},
                    coords={"eloss_over_t": list(eps), "rcrit": list(rcrit), "density": DENS,
                            "seed": np.arange(seeds)})
    return ds


def test_fit_recovers_known_coefficients_exactly_without_noise():
    y = truth(DENS, 0.51, 0.67, -0.3)
    f = fit_density_expansion(DENS, y, np.full(6, 1e-3))
    assert f["A"] == pytest.approx(0.51, abs=1e-12)
    assert f["B"] == pytest.approx(0.67, abs=1e-12)
    assert f["c"] == pytest.approx(-0.3, abs=1e-9)
    assert f["dof"] == 3 and f["birge"] == 1.0


def test_error_bars_cover_the_truth_at_their_stated_rate():
    """Pulls (fit - truth)/err over 400 synthetic fits: mean 0, standard deviation 1."""
    rng = np.random.default_rng(4)
    pulls = []
    for _ in range(400):
        e = np.full(12, 0.005)
        n = np.repeat(DENS, 2)
        f = fit_density_expansion(n, truth(n, 0.5, 0.68, -0.2) + e * rng.normal(size=12), e)
        pulls.append(((f["A"] - 0.5) / f["A_err"], (f["B"] - 0.68) / f["B_err"]))
    pulls = np.array(pulls)
    assert np.all(np.abs(pulls.mean(axis=0)) < 0.15)
    # Birge scaling only ever widens the errors, so the pulls' spread is at most ~1
    assert np.all((pulls.std(axis=0) > 0.8) & (pulls.std(axis=0) < 1.1))


def test_underestimated_errors_are_widened_by_the_scatter():
    """Block errors 3x too small: the Birge factor restores honest error bars."""
    rng = np.random.default_rng(5)
    pulls, birge = [], []
    for _ in range(300):
        e = np.full(18, 0.002)
        n = np.repeat(DENS, 3)
        f = fit_density_expansion(n, truth(n, 0.5, 0.68, -0.2) + 3 * e * rng.normal(size=18), e)
        pulls.append((f["A"] - 0.5) / f["A_err"])
        birge.append(f["birge"])
    assert 2.4 < np.median(birge) < 3.6
    assert 0.8 < np.std(pulls) < 1.25   # unscaled errors would give a spread of ~3


def test_without_correction_a_density_tilt_biases_A():
    """The reason the correction term is in the fit: c n shifts the end-point slope."""
    y = truth(DENS, 0.5, 0.68, -0.3)
    e = np.full(6, 1e-4)
    assert fit_density_expansion(DENS, y, e)["A"] == pytest.approx(0.5, abs=1e-9)
    assert abs(fit_density_expansion(DENS, y, e, correction=False)["A"] - 0.5) > 5e-3


def test_fit_map_over_a_synthetic_sweep():
    ds = synthetic(np.random.default_rng(1))
    fit = fit_map(ds)
    assert set(fit.dims) == {"eloss_over_t", "rcrit"}
    a = fit["A"].sel(eloss_over_t=0.1, rcrit=1.2)
    assert abs(float(a) - 0.51) < 4 * float(fit["A_err"].sel(eloss_over_t=0.1, rcrit=1.2))
    da = fit["dA"].sel(eloss_over_t=0.1)
    assert np.all(np.abs(da - 0.01) < 4 * fit["dA_err"].sel(eloss_over_t=0.1))
    assert np.all(fit["dA_err"].sel(eloss_over_t=0.0) == 0)
    assert np.allclose(fit["dA_paper"].sel(eloss_over_t=0.1), 0.01)
    assert np.allclose(fit["dB_flux"].sel(eloss_over_t=0.1), -0.1 * np.array([1.1, 1.2]))
    lines = map_verdicts(fit)
    assert len(lines) == 4 and all(line.startswith("[") for line in lines)


def test_fit_map_tolerates_failed_tasks_and_refuses_other_data():
    ds = synthetic(np.random.default_rng(2))
    ds["h_per_encounter"][0, 0, 0, 0] = np.nan  # a task that failed
    assert np.isfinite(fit_map(ds)["A"]).all()
    with pytest.raises(ParameterError, match="theory_paper_A"):
        fit_map(ds.drop_vars("theory_paper_A"))


def test_verdict_says_confirmed_only_when_the_alternative_is_excluded():
    assert "paper measure is confirmed" in verdict(0.030, 0.002, 0.031, 0.012)
    assert "flux measure is confirmed" in verdict(0.012, 0.002, 0.031, 0.012)
    assert "cannot tell" in verdict(0.02, 0.01, 0.031, 0.012)
    assert "excluded by both" in verdict(0.10, 0.002, 0.031, 0.012)


def test_seed_means_error_is_at_least_the_scatter():
    ds = synthetic(np.random.default_rng(3), noise=4.0, seeds=4)
    mean, err = seed_means(ds)
    scatter = ds["h_per_encounter"].std("seed", ddof=1) / 2
    assert np.all(err >= scatter - 1e-15)
    assert mean.dims == ("eloss_over_t", "rcrit", "density")


def test_kse_map_figure_draws_a_synthetic_sweep(tmp_path, figure_problems):
    from wetgas.figures.base import save
    from wetgas.figures.kse_map import kse_map

    ds = synthetic(np.random.default_rng(6))
    ds["dim"] = xr.full_like(ds["h_per_encounter"], 2)
    ds["n"] = xr.full_like(ds["h_per_encounter"], 36)
    fig = kse_map(ds)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "theory, flux measure (best estimate)" in labels
    assert "theory, the paper's convention" in labels
    assert figure_problems(fig) == []
    footer = next(t.get_text() for t in fig.texts if t.get_gid() == "provenance")
    assert "D = 2, N = 36" in footer  # from the data; what the data lacks shows as '?'
    assert "? collisions per task" in footer.replace("\n", " ")
    assert all(a.get_xlabel() for a in fig.axes) and all(a.get_ylabel() for a in fig.axes)
    (png,) = save(fig, tmp_path, "fig_kse_map", formats=("png",))
    assert png.stat().st_size > 10_000


def test_no_verdict_where_the_fit_form_does_not_describe_the_data():
    """A curved excess (like bound-pair rattling, ~1/n) at one E/T: the fit's chi^2
    probability is tiny there and the verdict says so instead of 'confirmed'."""
    ds = synthetic(np.random.default_rng(7), eps=(0.0, 0.1), rcrit=(1.1,))
    y = ds["h_per_encounter"]
    ds["h_per_encounter"] = y + xr.where(y["eloss_over_t"] == 0.1, 0.01 / y["density"], 0.0)
    fit = fit_map(ds)
    assert float(fit["pvalue"].sel(eloss_over_t=0.1, rcrit=1.1)) < 1e-6
    assert float(fit["pvalue"].sel(eloss_over_t=0.0, rcrit=1.1)) > 1e-3
    lines = map_verdicts(fit)
    assert lines and all("no verdict" in line and "confirmed" not in line for line in lines)
    assert "no verdict" in verdict(0.03, 0.002, 0.031, 0.012, pvalue=1e-5)
