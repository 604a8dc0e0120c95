"""analysis.wet_cycles: pieces into collision cycles, the theory's ln|det M| of each cycle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wetgas.analysis import wet_cycles as wc
from wetgas.analysis.ensemble import OUTCOME_BOUND, OUTCOME_OPEN, OUTCOME_SCATTER, scan_log
from wetgas.analysis.manifold import measure_manifold
from wetgas.errors import ParameterError
from wetgas.models import orbits
from wetgas.models.bridge import square_well
from wetgas.theory.deviation import deviation_matrix_numeric
from wetgas.theory.kse import bound_pair_collision_rate


def _records(**kw):
    n = len(kw["b"])
    base = {"t_cycle": np.zeros(n), "chi": np.full(n, 1.0), "speed_i": np.ones(n),
            "speed_j": np.ones(n), "cos_12": np.zeros(n), "outcome": np.ones(n, int),
            "bridged": np.zeros(n, int), "on_bound_pair": np.zeros(n, int),
            "after_bound": np.zeros(n, int)}
    return base | {k: np.asarray(v) for k, v in kw.items()}


def test_assign_pieces_bound_pair_and_third_grain():
    """N = 3: a bound pair (0, 1) with cores inside its bridge, a third grain's capture on
    it, and cores of a bridge that was open before the log (no record)."""
    #        cap01 core01 core01 cap02 core02 core01 core12(open before) cap01(again)
    i = np.array([0, 1, 0, 2, 0, 0, 1, 1])
    j = np.array([1, 0, 1, 0, 2, 1, 2, 0])
    rec = np.array([0, -1, -1, 1, -1, -1, -1, 2])
    cyc = wc.assign_pieces(i, j, rec, 3)
    np.testing.assert_array_equal(cyc, [0, 0, 0, 1, 1, 0, -1, 2])
    vals = np.arange(8.0) + 0.5
    per = wc.aggregate(vals, cyc, 3)
    np.testing.assert_allclose(per, [0.5 + 1.5 + 2.5 + 5.5, 3.5 + 4.5, 7.5])
    assert per.sum() + vals[cyc < 0].sum() == pytest.approx(vals.sum(), rel=1e-15)
    with pytest.raises(ParameterError, match="i, j"):
        wc.assign_pieces([0], [3], [0], 3)


def test_dry_log_has_only_scattering_cycles(warm_engine):
    """A dry log: every encounter is its own scattering cycle, and the theory's exact
    ln|det M| is the closed form of the dry collision with the logged b and x_i."""
    from wetgas.sim.engine import Simulation
    from wetgas.sim.initial import random_state

    st = random_state(2, 30, 0.05, 1.0, seed=4)
    sim = Simulation(st, log_events=True)
    sim.run(collisions=600)
    sc = scan_log(sim.event_log(), 30, 2, wet=False)
    rec = sc.records()
    masks = wc.cycle_classes(rec, wet=False)
    assert masks["dry"].all()
    assert not any(masks[c].any() for c in wc.CYCLE_CLASSES if c != "dry")
    th = wc.theory_log_det(rec, 2, eloss=0.0, rcrit=1.0)
    ok = np.isfinite(rec["t_free"])
    assert ok.sum() > 400 and not th["theory_bound"].any()
    x, b = rec["v_rel"][ok] * rec["t_free"][ok], rec["b"][ok]
    c = np.sqrt(1 - b * b)
    np.testing.assert_allclose(th["exact"][ok], np.log(np.abs(1 - 2 * (x + c) / c)),
                               rtol=1e-12)
    np.testing.assert_allclose(th["leading"][ok], np.log(2 * x / c), rtol=1e-12)


@pytest.mark.parametrize("b, w", [(0.3, 2.0), (0.8, 1.6)])
def test_wet_scattering_cycle_against_finite_differences(b, w):
    """exact ln|det M'| of a square-well scattering cycle from the logged (b, v_i, x_i)
    against finite differences of the direct integrator (an independent route)."""
    eloss, x_i = 0.1, 7.0
    model = square_well(1.1)
    assert not orbits.is_bound(model, b, w)
    v = w * 2 * math.sqrt(eloss)
    rec = _records(b=[b], v_rel=[v], t_free=[x_i / v])
    th = wc.theory_log_det(rec, 2, eloss=eloss, rcrit=1.1)
    J = deviation_matrix_numeric(model, b, w, x_i, 2)
    assert th["exact"][0] == pytest.approx(math.log(abs(np.linalg.det(J))), abs=2e-6)
    # leading form: ln(x_i |theta_b|), theta_b by a difference of the closed-form angle
    h = 1e-6
    thb = (orbits.scattering_angle(model, b + h, w) - orbits.scattering_angle(model, b - h, w)
           ) / (2 * h)
    assert th["leading"][0] == pytest.approx(math.log(x_i * abs(thb)), abs=1e-6)


def test_bound_cycle_uses_the_logged_t3_and_the_kinetic_rate():
    eloss, b, w, t3, x_i, n = 0.1, 0.5, 0.5, 40.0, 3.0, 0.03
    assert orbits.is_bound(square_well(1.1), b, w)
    v = w * 2 * math.sqrt(eloss)
    si, sj, c12 = 1.2, 0.7, 0.3
    rec = _records(b=[b], v_rel=[v], t_free=[x_i / v], t_cycle=[t3], outcome=[OUTCOME_BOUND],
                   speed_i=[si], speed_j=[sj], cos_12=[c12])
    th = wc.theory_log_det(rec, 2, eloss=eloss, rcrit=1.1, density=n)
    assert th["theory_bound"][0]
    assert th["leading"][0] == pytest.approx(math.log(x_i * v * t3), rel=1e-13)
    V = 0.5 * math.sqrt(si**2 + sj**2 + 2 * si * sj * c12)
    k = bound_pair_collision_rate(2, n, V)
    assert th["leading_t3_theory"][0] == pytest.approx(
        math.log(x_i * v) - math.log(k) - np.euler_gamma, rel=1e-13)
    # an open bound cycle (t_3 unknown) has no value
    rec["t_cycle"][:] = 0.0
    assert math.isnan(wc.theory_log_det(rec, 2, eloss=eloss, rcrit=1.1)["leading"][0])


def test_cycle_statistics_recovers_a_known_gap_and_slope():
    rng = np.random.default_rng(3)
    R = 4000
    outcome = np.where(rng.random(R) < 0.2, OUTCOME_BOUND, OUTCOME_SCATTER)
    outcome[-5:] = OUTCOME_OPEN
    t_cycle = np.ones(R)
    outcome[-8:-5] = OUTCOME_BOUND  # bound at a reflection, not yet ruptured: open too
    t_cycle[-8:] = 0.0
    bridged = (rng.random(R) < 0.3).astype(int)
    rec = {"outcome": outcome, "bridged": bridged, "on_bound_pair": bridged,
           "after_bound": np.zeros(R, int), "t_cycle": t_cycle}
    theory = rng.normal(3.0, 1.0, R)
    bound = outcome == OUTCOME_BOUND
    # scattering: theory + 0.5; bound: twice the theory (gap = theory, slope 2)
    meas = np.where(bound, 2 * theory, theory + 0.5) + rng.normal(0, 0.1, R)
    th = {f: theory for f in wc.THEORY_FORMS} | {"theory_bound": bound}
    s = wc.cycle_statistics(np.arange(R, dtype=float), meas, th, wc.cycle_classes(rec, True),
                            blocks=10)
    assert s["cycles"] == R - 8
    for cl in ("scatter_free", "bridged_scatter"):
        g, e = s[cl]["mean_gap_leading"]
        assert abs(g - 0.5) < 4 * e and e < 0.01
        a, ea = s[cl]["slope_leading"]
        assert abs(a - 1.0) < 4 * ea
    a, ea = s["bound_free"]["slope_leading"]
    assert abs(a - 2.0) < 4 * ea
    assert s["theory_class_mismatch"] == 0
    # the shares of the classes add up to the overall mean gap
    tot = sum(s[c]["share_gap_leading"][0] for c in wc.CYCLE_CLASSES if c in s)
    assert tot == pytest.approx(s["mean_gap_leading"][0], rel=1e-12)


def test_wet_run_cycles_add_up(warm_engine):
    """Every piece is in one cycle or unassigned; the kick term checks out."""
    r = measure_manifold(2, 16, 0.05, model="minimal", eloss=0.3, rcrit=1.1,
                         thermostat="rescale", transient=400, collisions=900,
                         per_collision=True, blocks=4, seed=2, keep_cycles=True)
    c = r["cycles"]
    assert c["sum_cycles_and_unassigned"] == pytest.approx(c["sum_pieces"], rel=1e-12)
    assert c["cycles"] > 50 and c["pieces_per_cycle"] > 1
    t = r["cycle_table"]
    # bound cycles collect the cores inside their bridge
    bound = t["class_bound_free"] | t["class_bridged_bound"]
    scat = t["class_scatter_free"]
    assert t["pieces"][bound].mean() > 2 * t["pieces"][scat].mean()
    k = c["kick_check"]
    assert k["kicks"] > 50 and k["mean_kick_term"] > 0
    # kick pieces exceed the others by k ln f (within errors)
    assert abs(k["kick_minus_other"] - k["mean_kick_term"]) < 3 * k["kick_minus_other_error"]


def test_events_are_moved_to_their_cycles():
    """Synthetic pieces: each piece's increment is its group's mean plus the growth of
    the events that fell in it (reflection 0.7, rupture -0.4); the reassignment recovers
    both and gives every cycle its own events' growth."""
    rng = np.random.default_rng(5)
    n, P = 6, 800
    i = rng.integers(0, n, P)
    j = (i + 1 + rng.integers(0, n - 1, P)) % n
    record = np.arange(P)  # every piece a capture: one cycle per piece
    cyc_true = np.zeros(P)
    ep = np.sort(rng.integers(1, P, 700))
    # events of the pair of an earlier piece (its bridge still open: no rupture before)
    src = np.array([rng.integers(0, p) for p in ep])
    kind = rng.integers(0, 2, ep.size)
    # feed only reflections through assign_pieces (ruptures would close the pair)
    pc, ev = wc.assign_pieces(i, j, record, n, (ep, i[src], j[src], np.zeros(ep.size, bool)))
    np.testing.assert_array_equal(pc, record)
    # a later capture of the same pair re-opens it: the event belongs to the latest one
    latest = np.array([max(q for q in range(p) if {i[q], j[q]} == {i[s], j[s]})
                       for p, s in zip(ep, src, strict=True)])
    np.testing.assert_array_equal(ev, latest)
    growth = np.array([0.7, -0.4])
    group = rng.integers(0, 3, P)
    base = np.array([1.0, 2.0, 5.0])[group]
    m = base.copy()
    np.add.at(m, ep, growth[kind])
    np.add.at(cyc_true, latest, growth[kind])
    r = wc.reassign_events(m, np.arange(P, dtype=float), pc, group, ep, latest, kind, P)
    np.testing.assert_allclose(r["coefficients"], growth, atol=1e-10)
    np.testing.assert_allclose(r["per_cycle"], base + cyc_true, atol=1e-10)
    assert r["per_cycle"].sum() == pytest.approx(m.sum(), rel=1e-12)
