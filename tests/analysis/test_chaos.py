"""The molecular-chaos collision ensemble: quadrature against the paper's, and Monte Carlo."""

from __future__ import annotations

import numpy as np
import pytest

from wetgas.analysis.chaos import (
    free_distance_pdf_prediction,
    free_distance_prediction,
    kac_event_log,
    time_mean_speed,
)
from wetgas.analysis.ensemble import ensemble_statistics, scan_log
from wetgas.errors import ParameterError
from wetgas.theory.pair import free_distance_stats


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("measure", ["paper", "flux"])
def test_tracer_rate_is_the_papers_average(dim, measure):
    """rate='tracer' is Eq. (average): an independent quadrature (prolate spheroidal)."""
    q = free_distance_prediction(dim, measure, "tracer", n_nodes=96)
    ref = free_distance_stats(dim, measure)
    # |v_1| + |v_2| has kinks the tensor rule resolves only algebraically (~1e-5 at 96)
    assert q["mean_xi_over_l"] == pytest.approx(ref.mean, abs=1e-4)
    assert q["mean_ln_xi_over_l"] == pytest.approx(ref.mean_log, abs=1e-4)


@pytest.mark.parametrize("dim", [2, 3])
def test_kinetic_prediction_converged_and_pdf_consistent(dim):
    a = free_distance_prediction(dim, n_nodes=24)
    b = free_distance_prediction(dim, n_nodes=48)
    for k in ("mean_xi_over_l", "mean_ln_xi_over_l"):
        assert a[k] == pytest.approx(b[k], abs=1e-10)
    u = np.linspace(-40.0, 5.0, 1501)  # y = e^u: the density peaks at y ~ v_i small
    y = np.exp(u)
    p = free_distance_pdf_prediction(y, dim, n_nodes=24)
    assert np.trapezoid(p * y, u) == pytest.approx(1.0, abs=1e-9)
    # the pdf's rule keeps the factor v_i in the integrand: algebraic convergence, ~2e-4
    assert np.trapezoid(y * p * y, u) == pytest.approx(b["mean_xi_over_l"], abs=5e-4)


@pytest.mark.parametrize("dim", [2, 3])
def test_kac_process_reproduces_the_derived_ensemble(dim):
    """Monte Carlo of a gas with molecular chaos built in against the quadrature."""
    N, C, skip = 1000, 200_000, 20_000
    log, v = kac_event_log(dim, N, C, seed=10 + dim)
    sc = scan_log(log, N, dim, False)
    t = log["time"]
    tail = {k: a[skip:] for k, a in log.items()}
    vel = v.copy()  # velocities at t[skip]: undo the later events, newest first
    for e in range(C - 1, skip - 1, -1):
        vel[log["i"][e]], vel[log["j"][e]] = log["vi_before"][e], log["vj_before"][e]
    speed = time_mean_speed(tail, vel, t[skip], t[-1])
    edges = np.linspace(t[skip], t[-1], 21)
    st = ensemble_statistics(sc, speed, t[-1] - t[skip], edges)
    pred = free_distance_prediction(dim)
    for k in ("mean_xi_over_l", "mean_ln_xi_over_l"):
        assert abs(st[k] - pred[k]) < 4 * st[k + "_error"], (k, st[k], pred[k])
    # and the paper's ensemble is excluded by the same data
    paper = free_distance_stats(dim, "paper")
    assert abs(st["mean_xi_over_l"] - paper.mean) > 20 * st["mean_xi_over_l_error"]


def test_bad_input():
    with pytest.raises(ParameterError, match="rate"):
        free_distance_prediction(2, rate="fast")
    with pytest.raises(ParameterError, match="dim"):
        free_distance_prediction(4)
    with pytest.raises(ParameterError, match="density"):
        kac_event_log(2, 10, 10, density=0.0)
