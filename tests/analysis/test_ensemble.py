"""The collision-ensemble scanner: hand-made logs with known answers, limits, the engine."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wetgas.analysis.chaos import kac_event_log, time_mean_speed
from wetgas.analysis.ensemble import (
    OUTCOME_BOUND,
    OUTCOME_SCATTER,
    ensemble_statistics,
    jackknife,
    scan_log,
)
from wetgas.errors import ParameterError


def make_log(events, D=2):
    """Event log from (kind, t, i, j, normal, vi_before, vj_before, vi_after, vj_after)."""
    keys = ("normal", "vi_before", "vj_before", "vi_after", "vj_after")
    return {"kind": np.array([e[0] for e in events], dtype=object),
            "time": np.array([e[1] for e in events], dtype=float),
            "i": np.array([e[2] for e in events], dtype=np.int64),
            "j": np.array([e[3] for e in events], dtype=np.int64),
            "step": np.full(len(events), -1, dtype=np.int64),
            **{k: np.array([e[4 + q] for e in events], dtype=float).reshape(-1, D)
               for q, k in enumerate(keys)}}


def elastic(kind, t, i, j, n, vi, vj):
    n, vi, vj = (np.asarray(a, dtype=float) for a in (n, vi, vj))
    vn = np.dot(vi - vj, n)
    return (kind, t, i, j, n, vi, vj, vi - vn * n, vj + vn * n)


def test_dry_hand_made_log():
    c = math.sqrt(0.75)  # b = 0.5: n at 30 degrees from g
    ev = [elastic("core", 1.0, 0, 1, [1, 0], [1, 0], [-1, 0]),
          elastic("core", 3.0, 1, 2, [c, 0.5], [2, 0], [0, 0]),
          elastic("core", 4.0, 0, 1, [0, 1], [0, 1], [0, -1])]
    sc = scan_log(make_log(ev), 3, 2, wet=False)
    r = sc.records()
    assert sc.nrec == 3
    assert np.isinf(r["t_free"][0]) and np.isinf(r["t_free"][1])  # grain 2 has no past
    assert r["t_free"][2] == 1.0  # later of t_last(0) = 1 and t_last(1) = 3
    assert r["tau_i"][2] == 3.0 and r["tau_j"][2] == 1.0
    assert r["b"][1] == pytest.approx(0.5, abs=1e-14) and r["b"][0] == 0.0
    assert r["v_rel"][2] == 2.0
    assert list(r["recollision"]) == [0, 0, 1]  # 0's previous partner was 1, 1's was 2
    assert np.all(r["outcome"] == OUTCOME_SCATTER)
    assert r["chi"][0] == pytest.approx(math.pi)  # head-on: g reversed
    assert r["chi"][1] == pytest.approx(math.pi - 2 * math.asin(0.5))  # pi - 2 arcsin b
    pr = sc.consecutive_pairs()
    # only grain 1 has two consecutive encounters with known free times (t = 3 and t = 4)
    assert list(pr["time"]) == [4.0]
    assert (pr["tau_prev"][0], pr["tau_next"][0]) == (2.0, 1.0)
    assert pr["b_prev"][0] == pytest.approx(0.5) and pr["b_next"][0] == 0.0
    assert pr["dot_vhat"][0] == 0.0  # (2, 0) before t = 3, (0, -1) before t = 4


def test_wet_hand_made_log_cycle_classes():
    ev = [("capture", 1.0, 0, 1, [1, 0], [1, 0], [-1, 0], [1, 0], [-1, 0]),
          ("reflection", 1.5, 0, 1, [1, 0], [-1, 0], [1, 0], [1, 0], [-1, 0]),
          # grain 2 is captured by grain 1 of the bound pair (0, 1): T5 hit, bridged capture
          ("capture", 2.0, 1, 2, [0, 1], [0, 1], [0, -1], [0, 1], [0, -1]),
          ("rupture", 2.5, 1, 2, [0, 1], [0, 1], [0, -1], [0, 0.5], [0, -0.5]),
          ("rupture", 3.0, 0, 1, [1, 0], [-2, 0], [0, 0], [-1.5, 0], [0.5, 0])]
    sc = scan_log(make_log(ev), 3, 2, wet=True)
    r = sc.records()
    assert sc.nrec == 2
    assert r["outcome"][0] == OUTCOME_BOUND and r["outcome"][1] == OUTCOME_SCATTER
    assert r["t_cycle"][0] == 2.0 and r["t_cycle"][1] == 0.5
    assert r["third_hits"][0] == 1 and r["on_bound_pair"][1] == 1
    assert r["bridged"][0] == 0 and r["bridged"][1] == 1
    assert r["chi"][0] == pytest.approx(math.pi)  # (2, 0) in, (-2, 0) out
    assert r["chi"][1] == pytest.approx(0.0)
    assert r["v_rel_final"][1] == 1.0
    assert list(r["after_bound"]) == [0, 0]  # no cycle had closed before either capture
    assert r["tau_i"][1] == 0.5  # grain 1's last velocity change: the reflection at 1.5
    assert np.isinf(r["t_free"][1])  # grain 2 has no past in the log


def test_first_capture_after_a_bound_rupture_is_marked():
    ev = [("capture", 1.0, 0, 1, [1, 0], [1, 0], [-1, 0], [1, 0], [-1, 0]),
          ("reflection", 1.5, 0, 1, [1, 0], [-1, 0], [1, 0], [1, 0], [-1, 0]),
          ("rupture", 2.0, 0, 1, [1, 0], [-1, 0], [1, 0], [-0.5, 0], [0.5, 0]),
          ("capture", 3.0, 1, 2, [0, 1], [0, 1], [0, -1], [0, 1], [0, -1]),
          ("rupture", 3.5, 1, 2, [0, 1], [0, 1], [0, -1], [0, 0.5], [0, -0.5]),
          ("capture", 4.0, 1, 2, [0, 1], [0, 1], [0, -1], [0, 1], [0, -1])]
    r = scan_log(make_log(ev), 3, 2, wet=True).records()
    assert list(r["after_bound"]) == [0, 1, 0]  # the scattering cycle (1, 2) reset it
    assert list(r["outcome"]) == [OUTCOME_BOUND, OUTCOME_SCATTER, 0]


def test_bridges_present_at_the_start_count_as_bridged():
    ev = [("capture", 1.0, 0, 2, [1, 0], [1, 0], [-1, 0], [1, 0], [-1, 0])]
    sc = scan_log(make_log(ev), 3, 2, wet=True, bonds=[[0, 1]])
    assert sc.records()["bridged"][0] == 1


def test_bad_input():
    with pytest.raises(ParameterError, match="kind"):
        scan_log(make_log([("bogus", 1.0, 0, 1, [1, 0], [1, 0], [0, 0], [1, 0], [0, 0])]),
                 2, 2, False)
    ev = [elastic("core", 2.0, 0, 1, [1, 0], [1, 0], [-1, 0]),
          elastic("core", 1.0, 0, 1, [1, 0], [1, 0], [-1, 0])]
    with pytest.raises(ParameterError, match="time"):
        scan_log(make_log(ev), 2, 2, False)
    with pytest.raises(ParameterError, match="dim"):
        scan_log(make_log(ev[:1]), 2, 4, False)


def test_jackknife_of_a_mean_is_the_standard_error_of_block_means():
    rng = np.random.default_rng(3)
    blocks = rng.normal(size=(10, 50))
    val, err = jackknife(lambda s, n: s / n, [blocks.sum(axis=1), np.full(10, 50.0)])
    means = blocks.mean(axis=1)
    assert val == pytest.approx(blocks.mean())
    assert err == pytest.approx(means.std(ddof=1) / math.sqrt(10), rel=1e-12)


def test_time_mean_speed_exact_on_a_hand_made_log():
    ev = [("core", 1.0, 0, 1, [1, 0], [1, 0], [-1, 0], [3, 0], [0, 0])]
    s = time_mean_speed(make_log(ev), np.array([[1.0, 0], [-1.0, 0]]), 0.0, 2.0)
    assert s == pytest.approx((1 * 1 + 3 * 1 + 1 * 1 + 0 * 1) / (2 * 2))


def test_n2_limit_every_encounter_is_a_recollision(warm_engine):
    """Two grains in a periodic box: each meets only the other, at equal speeds."""
    from wetgas.sim.engine import Simulation
    from wetgas.sim.initial import random_state

    st = random_state(2, 2, 0.05, seed=4, melt=0)
    sim = Simulation(st, model="dry", log_events=True)
    sim.run(collisions=60)
    log = sim.event_log()
    sc = scan_log(log, 2, 2, False)
    r = sc.records()
    ok = np.isfinite(r["t_free"])
    assert sc.nrec == len(log["time"]) and ok.sum() == sc.nrec - 1
    assert np.all(r["recollision"][1:] == 2)
    np.testing.assert_allclose(r["speed_i"], r["speed_j"], rtol=1e-12)
    np.testing.assert_allclose(r["t_free"][ok], np.diff(log["time"]), rtol=1e-12)
    np.testing.assert_allclose(r["v_rel"], 2 * r["speed_i"], rtol=1e-12)


def test_t_free_agrees_with_the_engine_accumulator(warm_engine):
    """Brute force (log replay) against the kernel's own streamed pair free time."""
    from wetgas.sim.engine import Simulation
    from wetgas.sim.initial import random_state

    st = random_state(2, 100, 0.05, seed=2)
    sim = Simulation(st, model="dry", log_events=True)
    sim.run(collisions=2000)
    sc = scan_log(sim.event_log(), 100, 2, False)
    n0 = sc.nrec
    sim.mark()
    sim.run(collisions=3000)
    sc.add(sim.event_log())
    ff = sim.free_flight()
    r = sc.records()
    tf = r["t_free"][n0:]
    ok = np.isfinite(tf)
    assert ok.sum() == ff["n_pair"]
    assert tf[ok].mean() == pytest.approx(ff["mean_pair_free_time"], rel=1e-10)


def test_kac_log_has_the_molecular_chaos_ensemble():
    """b ~ (D-1) b^(D-2), consecutive b uncorrelated (errors from the known law, not blocks).

    The free-distance moments of the same process are checked in test_chaos.py.
    """
    for D in (2, 3):
        log, v = kac_event_log(D, 500, 60_000, seed=D)
        sc = scan_log(log, 500, D, False)
        t = log["time"]
        edges = np.linspace(t[10_000], t[-1], 21)
        st = ensemble_statistics(sc, float(np.mean(np.linalg.norm(v, axis=1))),
                                 edges[-1] - edges[0], edges)
        n = st["encounters"]
        assert n == np.sum((t >= edges[0]) & (t <= edges[-1]))
        sd_b = math.sqrt((D - 1) / (D + 1) - ((D - 1) / D) ** 2)  # <b^2> = (D-1)/(D+1)
        assert abs(st["mean_b"] - (D - 1) / D) < 4 * sd_b / math.sqrt(n)
        cc = st["consecutive_correlations"]
        assert abs(cc["impact_parameter"]) < 4 / math.sqrt(cc["pairs"])


def test_open_bound_cycles_leave_the_bound_time_statistics_alone():
    from wetgas.analysis.ensemble import _wet_statistics

    # (0, 1) binds and ruptures after 2.0 with one third-grain hit; (2, 3) binds (its
    # first reflection) and is still bound when the log ends: its outcome is known,
    # its bound time and third-grain hits are not
    ev = [("capture", 1.0, 0, 1, [1, 0], [1, 0], [-1, 0], [1, 0], [-1, 0]),
          ("reflection", 1.5, 0, 1, [1, 0], [-1, 0], [1, 0], [1, 0], [-1, 0]),
          ("capture", 2.0, 1, 4, [0, 1], [0, 1], [0, -1], [0, 1], [0, -1]),
          ("rupture", 2.5, 1, 4, [0, 1], [0, 1], [0, -1], [0, 0.5], [0, -0.5]),
          ("capture", 2.6, 2, 3, [1, 0], [1, 0], [-1, 0], [1, 0], [-1, 0]),
          ("reflection", 2.8, 2, 3, [1, 0], [-1, 0], [1, 0], [1, 0], [-1, 0]),
          ("rupture", 3.0, 0, 1, [1, 0], [-2, 0], [0, 0], [-1.5, 0], [0.5, 0])]
    rec = scan_log(make_log(ev), 5, 2, wet=True).records()
    out = _wet_statistics(rec, np.zeros(len(rec["outcome"]), dtype=np.int64), 1)
    assert out["mean_bound_time"] == 2.0  # not (2.0 + 0) / 2
    assert out["third_grain_hits_per_bound_cycle"] == 1.0
    assert out["bound_cycles_hit_by_third_grain"] == 1.0
    assert out["bound_fraction"] == pytest.approx(2 / 3)  # outcomes known: 2 bound, 1 not
