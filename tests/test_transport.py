"""Transport: Einstein–Helfand moments and MSD from the event log, their driver and CLI,
and the Chapman–Enskog theory (closed forms against the collision-integral quadrature)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from wetgas.analysis.transport import TransportMeter
from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state
from wetgas.sim.observables import contact_value, packing_fraction
from wetgas.theory.transport import dilute, dilute_first_sonine
from wetgas.theory.transport import enskog as _enskog


def enskog(dim, density):
    return _enskog(dim, density, contact_value(dim, packing_fraction(dim, density)))


# -- theory ----------------------------------------------------------------------------
@pytest.mark.parametrize("dim", [2, 3])
def test_first_sonine_quadrature_reproduces_the_hard_sphere_closed_forms(dim):
    """The collision integrals from the package's scattering angle theta(b, w = inf) and
    the weak-form brackets, at first Sonine order, against the closed forms (derived
    separately: D_0 = D Gamma(D/2) / (4 pi^((D-1)/2) n), eta_0, kappa_0)."""
    r = dilute(dim, 0.0, order=1, density=0.7)
    ref = dilute_first_sonine(dim, density=0.7)
    for key in ("self_diffusion", "shear_viscosity", "thermal_conductivity"):
        assert r[key] == pytest.approx(ref[key], rel=1e-10), key
    assert r["p_bound"] == pytest.approx(0.0, abs=1e-12)


def test_higher_sonine_orders_converge_to_chapman_cowling():
    """D = 3: exact / first-Sonine ratios 1.016 (eta), 1.025 (kappa), 1.019 (D)
    (Chapman & Cowling 1970); the fourth order is within 1e-3 of them, from below."""
    r = dilute(3, 0.0, order=4)
    f = r["first_sonine"]
    for key, ratio in (("shear_viscosity", 1.016034), ("thermal_conductivity", 1.025218),
                       ("self_diffusion", 1.01896)):
        got = r[key] / f[key]
        assert ratio - 1e-3 < got <= ratio + 1e-4, (key, got)


def test_enskog_closed_forms_in_three_dimensions():
    """Enskog in D = 3 in Chapman & Cowling's form eta / (eta_0 b n) = 1/y + 0.8 + 0.7712 y
    (first Sonine: 4/25 + 48/(25 pi)), kappa: 1/y + 1.2 + 0.7674 y, y = b n chi."""
    n = 0.4
    e = enskog(3, n)
    b = 2 * math.pi / 3
    y = b * n * e["chi"]
    d0 = dilute_first_sonine(3)
    assert e["shear_viscosity"] == pytest.approx(
        d0["shear_viscosity"] * b * n * (1 / y + 0.8 + (4 / 25 + 48 / (25 * math.pi)) * y))
    assert e["thermal_conductivity"] == pytest.approx(
        d0["thermal_conductivity"] * b * n * (1 / y + 1.2 + (9 / 25 + 32 / (25 * math.pi)) * y))
    assert e["compressibility_factor"] == pytest.approx(1 + y)


def test_enskog_dilute_limit_and_disks():
    for dim in (2, 3):
        e = enskog(dim, 1e-6)
        d = dilute_first_sonine(dim, 1e-6)
        for key in ("self_diffusion", "shear_viscosity", "thermal_conductivity"):
            assert e[key] == pytest.approx(d[key], rel=1e-5)
    # disks (Gass 1971): eta / eta_0 = 1/chi + 2 phi + (1 + 8/pi) phi^2 chi
    e = enskog(2, 0.3)
    phi, chi = e["phi"], e["chi"]
    eta0 = dilute_first_sonine(2)["shear_viscosity"]
    assert e["shear_viscosity"] == pytest.approx(
        eta0 * (1 / chi + 2 * phi + (1 + 8 / math.pi) * phi**2 * chi))


def test_wet_theory_loses_energy_and_binds():
    r = dilute(3, 0.3, 1.1, order=1)
    assert 0.05 < r["p_bound"] < 0.3
    assert r["zeta_over_nu"] == pytest.approx(0.1)
    dry = dilute(3, 0.0, order=1)
    # the inelastic scattering cycles transfer less momentum per capture than cores
    assert r["shear_viscosity"] > dry["shear_viscosity"]


# -- the measurement -------------------------------------------------------------------
def _wrap(dx, box):
    return dx - box * np.round(dx / box)


def _brute_moments(state, log, t_end, ucum):
    """Independent replay: all particles moved between consecutive events, pair
    separations from the replayed positions (minimum image), energies from the bonds."""
    D = state.dim
    pos = state.pos.copy()
    vel = state.vel.copy()
    bonds = {tuple(p): int(s) for p, s in zip(state.bonds, state.bond_step, strict=True)}
    G = np.zeros((D, D))
    Ge = np.zeros(D)
    t = state.time

    def energies():
        e = 0.5 * np.sum(vel**2, axis=1)
        for (i, j), s in bonds.items():
            e[i] += 0.5 * ucum[s]
            e[j] += 0.5 * ucum[s]
        return e

    for k in range(len(log["time"])):
        dt = log["time"][k] - t
        e = energies()
        G += np.einsum("ia,ib->ab", vel, vel) * dt
        Ge += np.einsum("ia,i->a", vel, e) * dt
        pos += vel * dt
        t = log["time"][k]
        i, j = int(log["i"][k]), int(log["j"][k])
        rij = _wrap(pos[j] - pos[i], state.box)
        dpj = log["vj_after"][k] - log["vj_before"][k]
        dki = 0.5 * (log["vi_after"][k] @ log["vi_after"][k]
                     - log["vi_before"][k] @ log["vi_before"][k])
        dkj = 0.5 * (log["vj_after"][k] @ log["vj_after"][k]
                     - log["vj_before"][k] @ log["vj_before"][k])
        G += np.outer(rij, dpj)
        Ge += 0.5 * rij * (dkj - dki)
        vel[i], vel[j] = log["vi_after"][k], log["vj_after"][k]
        key = (min(i, j), max(i, j))
        kind = log["kind"][k]
        if kind == "capture":
            bonds[key] = 0
        elif kind == "rupture":
            del bonds[key]
        elif kind in ("step_in", "step_out"):
            bonds[key] = int(log["step"][k])
        # the event radius the meter uses: |r_ij| at the event
        expect = 1.0 if kind in ("core", "capture") else None
        if expect is not None:
            assert np.linalg.norm(rij) == pytest.approx(expect, abs=1e-9)
    dt = t_end - t
    e = energies()
    G += np.einsum("ia,ib->ab", vel, vel) * dt
    Ge += np.einsum("ia,i->a", vel, e) * dt
    return G, Ge


@pytest.mark.parametrize("dim, model, steps", [(2, "dry", 1), (3, "minimal", 1),
                                                (3, "extended", 4), (2, "extended", 3)])
def test_helfand_moments_match_a_brute_force_replay(dim, model, steps):
    """The meter's moments (kinetic flights + collisional transfer at the event radius)
    against a replay that moves every particle at every event and takes the pair
    separation from positions (cores, captures, staircase steps, reflections, ruptures)."""
    n = 12
    st = random_state(dim, n, 0.12, temperature=1.0, seed=3, rcrit=1.3)
    kw = {} if model == "dry" else {"eloss": 0.8, "rcrit": 1.3, "steps": steps}
    sim = Simulation(st, model=model, log_events=True, seed=3, chunk=400, **kw)
    sim.run(collisions=200)
    start = sim.state()
    meter = TransportMeter(sim, sample_interval=1e6, lags=4)
    # a second, identical engine whose log the brute force reads
    twin = Simulation.from_state(start, log_events=True)
    meter.advance(600)
    twin.run(collisions=200)  # the meter's pieces: to the chunk boundaries 400, 800
    twin.run(collisions=400)
    log = twin.event_log()
    kinds = set(log["kind"])
    if model != "dry":
        assert {"capture", "rupture"} <= kinds, kinds
    ucum = np.concatenate([[0.0], np.cumsum(sim.dE)]) if model != "dry" else np.zeros(2)
    G, Ge = _brute_moments(start, log, twin.time, ucum)
    assert twin.time == meter.sim.time
    np.testing.assert_allclose(meter.G, G, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(meter.Ge, Ge, rtol=1e-9, atol=1e-9)
    assert meter.misc[2] == 0.0  # replayed velocities equal the logged ones bitwise


def test_pressure_from_the_moments_matches_carnahan_starling():
    """The moment's mean pressure (kinetic + collisional virial) against the
    Carnahan–Starling Z = 1 + 4 phi chi, accurate to ~0.1 % at phi = 0.157."""
    st = random_state(3, 256, 0.3 * math.pi / 6, temperature=1.0, seed=5)
    sim = Simulation(st, log_events=True, seed=5)
    sim.run(collisions=20000)
    meter = TransportMeter(sim, lags=10)
    meter.advance(100000)
    r = meter.result()
    z = r.pressure / (r.density * r.temperature)
    assert z == pytest.approx(enskog(3, 0.3)["compressibility_factor"], rel=0.01)
    assert r.replay_mismatch[1] < 1e-9


def test_msd_and_green_kubo_agree_on_one_run():
    """Two estimators of D on the same trajectory: the MSD slope and the running
    Green–Kubo integral <v(0) . Delta r(t)> / D over the fit window."""
    st = random_state(2, 200, 0.2, temperature=1.0, seed=7)
    sim = Simulation(st, log_events=True, seed=7)
    sim.run(collisions=10000)
    meter = TransportMeter(sim, lags=20, block_collisions=15000)
    meter.advance(150000)
    r = meter.result()
    assert r.blocks >= 5
    err = max(r.self_diffusion_error, r.self_diffusion_gk_error)
    assert abs(r.self_diffusion - r.self_diffusion_gk) < 2 * err
    assert r.self_diffusion_error < 0.05 * r.self_diffusion


def test_meter_resumes_bitwise_with_a_thermostat():
    st = random_state(3, 32, 0.08, temperature=1.0, seed=9, rcrit=1.2)
    kw = {"model": "minimal", "eloss": 0.3, "rcrit": 1.2, "thermostat": "rescale",
          "thermostat_every": 50, "chunk": 300, "log_events": True, "seed": 9}
    a = TransportMeter(Simulation(st, **kw), lags=5, block_collisions=700)
    a.advance(1000)
    d = {k: np.array(v) if not isinstance(v, str) else v for k, v in a.state_dict().items()}
    b = TransportMeter.from_state_dict(d)
    a.advance(1500)
    b.advance(1500)
    for key in TransportMeter._ARRAYS:
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
    assert a.result().shear_viscosity == b.result().shear_viscosity


@pytest.mark.parametrize("thermostat", ["andersen", "rescale"])
def test_kicks_fall_on_piece_ends(thermostat):
    """A kick changes velocities without an event: the replay must meet every kick at a
    piece end, else the logged velocities before the next events disagree with it."""
    st = random_state(2, 40, 0.1, temperature=1.0, seed=4)
    sim = Simulation(st, thermostat=thermostat, thermostat_every=30, chunk=70,
                     log_events=True, seed=4, restitution=0.9)
    meter = TransportMeter(sim, lags=4, block_collisions=500)
    meter.advance(1000)
    assert meter.misc[2] == 0.0
    assert meter.pos_mismatch < 1e-9


def test_driver_resume_is_bitwise_and_writes_its_files(tmp_path):
    from wetgas.runs.config import TransportConfig
    from wetgas.runs.simulate import RunInterrupted
    from wetgas.runs.transport import SUMMARY_KEYS, WALL_KEYS, run_transport

    cfg = TransportConfig.from_dict({
        "dim": 2, "n": 40, "density": 0.1, "model": "minimal", "eloss": 0.2, "rcrit": 1.2,
        "temperature": 1.0, "thermostat": "rescale", "seed": 4,
        "transport": {"warmup": 500, "collisions": 3000, "lags": 8, "chunk": 400}})
    full = run_transport(cfg, out=tmp_path / "a", checkpoint_seconds=None)
    assert tuple(full) == SUMMARY_KEYS
    calls = []

    def stop(info):
        calls.append(info)
        return len(calls) == 4

    with pytest.raises(RunInterrupted):
        run_transport(cfg, out=tmp_path / "b", progress=stop, checkpoint_seconds=None)
    part = run_transport(cfg, out=tmp_path / "b", resume=True, checkpoint_seconds=None)
    for key in SUMMARY_KEYS:
        if key not in WALL_KEYS:
            assert part[key] == full[key], key
    saved = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert saved["shear_viscosity"] == full["shear_viscosity"]
    assert (tmp_path / "a" / "curves.csv").read_text().startswith("lag_time,msd,gk")


def test_cli_transport_json(tmp_path):
    from typer.testing import CliRunner

    from wetgas.cli.main import app

    res = CliRunner().invoke(app, ["transport", "--dim", "3", "--n", "64", "--density",
                                   "0.2", "--model", "dry", "--temperature", "1",
                                   "--collisions", "4000", "--lags", "6", "--seed", "1",
                                   "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    for key in ("self_diffusion", "shear_viscosity", "thermal_conductivity",
                "self_diffusion_error", "shear_viscosity_error",
                "thermal_conductivity_error", "self_diffusion_infinite_n",
                "enskog_self_diffusion", "shear_viscosity_enskog_ratio"):
        assert key in d
    res = CliRunner().invoke(app, ["theory", "transport", "--dim", "2", "--eps", "0",
                                   "--order", "1", "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["shear_viscosity"] == pytest.approx(
        dilute_first_sonine(2)["shear_viscosity"])


@pytest.mark.parametrize("flag, value", [("--order", "9"), ("--eps", "-1"), ("--eps", "nan"),
                                         ("--dim", "4"), ("--rcrit", "1")])
def test_cli_theory_transport_refuses_bad_input(flag, value):
    from typer.testing import CliRunner

    from wetgas.cli.main import app

    args = ["theory", "transport", "--dim", "2", "--eps", "0.1", "--order", "1"]
    args[args.index(flag) + 1 if flag in args else len(args):] = (
        [value] + args[args.index(flag) + 2:] if flag in args else [flag, value])
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 2 and "Traceback" not in res.output, res.output
    assert res.stdout == ""


# -- validation (long) -----------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
def test_dilute_gas_approaches_chapman_enskog(dim):
    """n sigma^D = 0.02: measured / Enskog within 3 sigma of the exact dilute
    (infinite-Sonine) factors computed by the theory."""
    st = random_state(dim, 400, 0.02 * (math.pi / 4 if dim == 2 else math.pi / 6) * 1.0,
                      temperature=1.0, seed=11)
    sim = Simulation(st, log_events=True, seed=11)
    sim.run(collisions=20000)
    meter = TransportMeter(sim)
    meter.advance(1_500_000)
    r = meter.result()
    th = dilute(dim, 0.0, order=4)
    ens = enskog(dim, r.density)
    for key, val, err in (("shear_viscosity", r.shear_viscosity, r.shear_viscosity_error),
                          ("thermal_conductivity", r.thermal_conductivity,
                           r.thermal_conductivity_error)):
        factor = th[key] / th["first_sonine"][key]
        assert abs(val / ens[key] - factor) < 3 * err / ens[key] + 0.02, key


def test_an_aggregating_gas_is_flagged():
    """A strongly binding thermostatted gas clusters: the summary says its coefficients
    are not those of a homogeneous state."""
    from wetgas.runs.config import TransportConfig
    from wetgas.runs.transport import run_transport

    cfg = TransportConfig.from_dict({
        "dim": 2, "n": 40, "density": 0.2, "model": "minimal", "eloss": 3.0, "rcrit": 1.5,
        "temperature": 1.0, "thermostat": "rescale", "seed": 2,
        "transport": {"warmup": 2000, "collisions": 2000, "lags": 5}})
    s = run_transport(cfg)
    assert s["largest_cluster_fraction"] > 0.1
    assert any("aggregates" in note for note in s["notes"])


def test_resume_with_another_configuration_names_the_key(tmp_path):
    from wetgas.errors import ParameterError
    from wetgas.runs.config import TransportConfig
    from wetgas.runs.transport import run_transport

    base = {"dim": 2, "n": 30, "density": 0.05, "model": "dry", "temperature": 1.0,
            "seed": 1, "transport": {"collisions": 2000, "lags": 4}}
    run_transport(TransportConfig.from_dict(base), out=tmp_path)
    with pytest.raises(ParameterError, match="seed: 1 in the run, 2 given"):
        run_transport(TransportConfig.from_dict({**base, "seed": 2}), out=tmp_path,
                      resume=True)
