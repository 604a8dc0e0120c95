"""The wet Kac process: its log rebuilt by brute force (with the switches
bridged_captures / binding too), energy bookkeeping, the exact linearisation against
finite differences, the dry limit, the binary bound fraction, the integrable bound pair,
the default pinned to the run before the switches, and bad input."""

import math

import numpy as np
import pytest

from wetgas.analysis.kac_lyapunov import kac_lyapunov
from wetgas.analysis.kac_wet import (
    C_CAP_BRIDGED,
    C_CONTACT_DRY,
    C_FREE_BOUND,
    C_FREE_FIRST,
    C_RELEASE,
    C_SHIELDED,
    WetKacState,
    _shielded,
    _wet_kernel,
    _WetReplay,
    initial_velocities,
    kac_wet_lyapunov,
    wet_kac_log,
)
from wetgas.errors import ParameterError
from wetgas.sim.observables import bound_fraction
from wetgas.tangent import _kernels as TK

RC = 1.1


def _kinetic(v):
    return 0.5 * float(np.sum(np.square(v)))


@pytest.mark.parametrize("bridged_captures,binding", [(True, True), (False, True),
                                                      (True, False)])
def test_log_rebuilt_by_brute_force_and_energy_bookkeeping(bridged_captures, binding):
    # every bridge's r is streamed here from the logged velocities alone (kicks included):
    # its own events must sit on |r| = 1 or r_crit with the logged normal and the right
    # sign of v_r, r must stay in the annulus, and only ruptures change the pair's energy,
    # by exactly -E_loss (radial energy v_r^2 / 4 > E_loss, else a reflection, or with
    # binding=False a release that changes no velocity); with bridged_captures=False no
    # capture touches a bridged grain, such contacts are elastic cores of an unbridged pair
    E = 0.4
    log, (ke, kf, kvm), st = wet_kac_log(2, 12, 0.08, E, RC, collisions=4000, seed=5,
                                         bridged_captures=bridged_captures, binding=binding)
    kind, t, ii, jj, nrm, vib, vjb, via, vja, rad = log
    vel0 = initial_velocities(2, 12, np.random.default_rng(5))  # the run's first draws
    cur = dict(enumerate(vel0))
    bridges = {}
    q = 0
    counts = dict.fromkeys((TK.T_CAPTURE, TK.T_CORE, TK.T_RUPTURE, TK.T_REFLECT), 0)
    on_bridged = dry = released = 0
    lost = 0.0  # by ruptures since the last kick

    def stream(p, now):
        for (a, b), br in bridges.items():
            if p in (a, b):
                br[0] = br[0] + (cur[b] - cur[a]) * (now - br[1])
                br[1] = now
                assert 1 - 1e-9 < np.linalg.norm(br[0]) < RC + 1e-9

    for e in range(len(t)):
        i, j = int(ii[e]), int(jj[e])
        np.testing.assert_allclose(cur[i], vib[e], atol=1e-12)
        np.testing.assert_allclose(cur[j], vjb[e], atol=1e-12)
        stream(i, t[e])
        stream(j, t[e])
        vr = float((vjb[e] - vib[e]) @ nrm[e])
        dK = _kinetic(via[e]) + _kinetic(vja[e]) - _kinetic(vib[e]) - _kinetic(vjb[e])
        counts[int(kind[e])] += 1
        bridged = any(p in pair for pair in bridges for p in (i, j))
        if kind[e] == TK.T_CAPTURE:
            assert (i, j) not in bridges and (j, i) not in bridges and vr < 0
            assert bridged_captures or not bridged
            on_bridged += bridged
            bridges[(i, j)] = [nrm[e].copy(), t[e]]
        elif (i, j) not in bridges:  # a contact that formed no bridge
            assert not bridged_captures and bridged and (j, i) not in bridges
            assert kind[e] == TK.T_CORE and rad[e] == 1.0 and vr < 0
            dry += 1
        else:
            r = bridges[(i, j)][0]
            assert abs(np.linalg.norm(r) - rad[e]) < 1e-9
            np.testing.assert_allclose(nrm[e], r / np.linalg.norm(r), atol=1e-9)
            if kind[e] == TK.T_CORE:
                assert rad[e] == 1.0 and vr < 0
            else:
                assert rad[e] == RC and vr > 0
                assert (kind[e] == TK.T_RUPTURE) == (vr * vr / 4 > E or not binding)
        if kind[e] == TK.T_RUPTURE and vr * vr / 4 <= E:  # released without loss
            assert not binding
            assert np.array_equal(via[e], vib[e]) and np.array_equal(vja[e], vjb[e])
            released += 1
            del bridges[(i, j)]
        elif kind[e] == TK.T_RUPTURE:
            assert abs(dK + E) < 1e-12
            lost += E
            del bridges[(i, j)]
        else:
            assert abs(dK) < 1e-12
        cur[i], cur[j] = via[e].copy(), vja[e].copy()
        while q < len(ke) and ke[q] == e:  # the thermostat: every grain streamed, rescaled
            for p in range(12):
                stream(p, t[e])
            mean = np.mean(list(cur.values()), axis=0)
            for p in range(12):
                np.testing.assert_allclose(cur[p] - mean, kvm[q][p], atol=1e-12)
                cur[p] = kvm[q][p] * kf[q]
            q += 1
            lost = 0.0
    assert q == len(ke) and len(ke) == (counts[TK.T_CAPTURE] + counts[TK.T_CORE]) // 3
    # cores come from bound pairs above all (27 of them with binding=False)
    assert min(counts[TK.T_CAPTURE], counts[TK.T_RUPTURE]) > 100 and counts[TK.T_CORE] > 20
    # each switch bites: what it removes is absent, what it adds is there
    if binding:
        assert counts[TK.T_REFLECT] > 100 and released == 0
    else:
        assert counts[TK.T_REFLECT] == 0 and released > 100
    if bridged_captures:
        assert on_bridged > 100 and dry == 0
    else:
        assert on_bridged == 0 and dry > 100
    assert (st.count[C_CONTACT_DRY], st.count[C_RELEASE]) == (dry, released)
    assert st.count[C_CAP_BRIDGED] == on_bridged
    for p in range(12):
        stream(p, t[-1])
    assert sorted(bridges) == sorted(zip(st.bi[: st.nb[0]], st.bj[: st.nb[0]], strict=True))
    for s in range(st.nb[0]):
        np.testing.assert_allclose(st.r0[s], bridges[(st.bi[s], st.bj[s])][0], atol=1e-9)
    assert abs(_kinetic(vel0) - st.K0) < 1e-12 and abs(_kinetic(st.vel) + lost - st.K0) < 1e-9


def _pair(vel, r, eloss, events, kick_every, K0, binding=True):
    """A bridged pair run for ``events`` own events (no random contacts: it is bridged);
    the thermostat's target ``K0`` stays that of the unperturbed run."""
    st = WetKacState(vel)
    st.nb[0], st.bi[0], st.bj[0], st.r0[0] = 1, 0, 1, r
    st.slot[0, 1] = st.slot[1, 0] = 0
    st.deg[:] = 1
    out = _wet_kernel(*st.arrays(), 10**6, events, 1.0, RC, eloss, kick_every, K0,
                      np.random.default_rng(0), True, binding, True, False)
    return out, st


@pytest.mark.parametrize("eloss,kick_every,binding", [(5.0, 0, True), (5.0, 2, True),
                                                      (0.3, 1, True), (5.0, 0, False)])
def test_tangent_of_a_bridged_pair_matches_finite_differences(eloss, kick_every, binding):
    # deterministic cycles (reflections / a rupture, cores, kicks): the replay's exact
    # maps on this log against central differences of the generator itself; the kick
    # removes the mean velocity, which its map (as the EDMD driver's) does not linearise:
    # with kicks only the relative motion (r, v_1 - v_0) is compared; binding=False: a
    # core, then the release at r_crit, whose map is the identity
    vel = np.array([[0.8, -0.35], [-0.8, 0.35]])
    K0 = _kinetic(vel)
    r = np.array([1.05, 0.02])
    events = 9 if eloss > 1 and binding else 2  # the unbound pair: a core, then the rupture
    (arrs, ke, kf, kvm), st = _pair(vel, r, eloss, events, kick_every, K0, binding)
    assert binding or arrs[0][-1] == TK.T_RUPTURE and st.nb[0] == 0
    assert len(ke) == (0 if kick_every == 0 else np.sum(arrs[0] == TK.T_CORE) // kick_every)
    assert len(arrs[0]) == events
    t_f = float(st.now[0]) + 0.01

    def final(z):
        _, s2 = _pair(z[:4].reshape(2, 2), z[4:], eloss, events, kick_every, K0, binding)
        u = s2.vel[1] - s2.vel[0]
        return np.concatenate([s2.r0[0] + u * (t_f - s2.now[0]), s2.vel.ravel()])

    z0 = np.concatenate([vel.ravel(), r])
    h = 1e-6
    rep = _WetReplay(2, 2, 6, np.random.default_rng(0))
    rep.x = np.array([[0.0, 0.0], r])
    rep.T[:] = 0.0
    fd = np.empty((6, 6))
    for a in range(6):  # directions: dv_0, dv_1 (4), dq_1 (2)
        dz = np.zeros(6)
        dz[a] = h
        fd[a] = (final(z0 + dz) - final(z0 - dz)) / (2 * h)
        row = [2, 3, 6, 7, 4, 5][a]
        rep.T[row, a] = 1.0
    v = vel.copy()
    rep.kicks = (ke, kf, kvm)
    rep._run(arrs, v, 0, events)
    TK.sync_all(t_f, rep.x, v, rep.tl, rep.T, rep.none)
    tan = np.stack([rep.T[4:6] - rep.T[0:2], rep.T[2:4], rep.T[6:8]]).reshape(6, 6).T
    if kick_every:  # outputs (r, v_1 - v_0); directions (relative dv, dr)
        rel = np.array([[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0],
                        [0, 0, -1, 0, 1, 0], [0, 0, 0, -1, 0, 1]], dtype=float)
        tan, fd = tan @ rel.T, fd @ rel.T
    np.testing.assert_allclose(tan, fd, atol=2e-6 * max(1.0, np.abs(fd).max()))
    assert rep.diag[TK.G_RADIUS] < 1e-9  # the pair's replayed positions are the real ones
    np.testing.assert_allclose(v, st.vel, atol=1e-12)


def test_no_energy_loss_is_the_dry_kac_process():
    # E_loss = 0: a rupture changes nothing (skipped by the replay), a bridge only bars
    # the pair's random contacts for the flight to r_crit: h per collision as the dry one
    kw = {"collisions": 12_000, "blocks": 8, "seed": 4}
    wet = kac_wet_lyapunov(2, 16, 0.03, 0.0, RC, thermostat=False, **kw)
    dry = kac_lyapunov(2, 16, 0.03, **kw)
    err = math.hypot(wet.h_all_error, dry.h_per_collision_error)
    assert abs(wet.h_all - dry.h_per_collision) < 3.5 * err
    assert err < 0.02 and wet.bound_fraction == 0.0
    log, _, _ = wet_kac_log(2, 16, 0.03, 0.0, RC, collisions=2000, thermostat=False, seed=4)
    rup = log[0] == TK.T_RUPTURE
    assert rup.sum() > 1000
    assert np.array_equal(log[5][rup], log[7][rup]) and np.array_equal(log[6][rup], log[8][rup])


def test_bound_fraction_of_free_captures_is_the_binary_theory():
    # molecular chaos: two free grains meet with the flux weight of a Maxwell gas, so the
    # fraction bound at their first arrival at r_crit is the square well's P_bound
    # (at E_loss / T = 0.1: long-lived bound pairs, as at 0.5, would hold the cold part of
    # the energy and leave the free grains hotter than T)
    log, _, st = wet_kac_log(2, 36, 0.02, 0.1, RC, collisions=400_000, seed=2)
    n, k = int(st.count[C_FREE_FIRST]), int(st.count[C_FREE_BOUND])
    p = k / n
    assert n > 100_000
    assert abs(p - bound_fraction(0.1, RC, 2)) < 3.0 * math.sqrt(p * (1 - p) / n)


def test_a_bound_pair_is_integrable():
    # N = 2, E_loss >> T: bound at the first capture for ever, an annulus billiard with
    # conserved energy and angular momentum: tangent vectors grow at most linearly, so
    # lambda_1 t <= ln(t_end / t_start) + O(1); the free pair (E_loss = 0, the random
    # Lorentz gas) grows exponentially on the same run length
    kw = {"collisions": 20_000, "transient": 200, "thermostat": False, "seed": 3}
    bound = kac_wet_lyapunov(2, 2, 0.01, 100.0, RC, **kw)
    free = kac_wet_lyapunov(2, 2, 0.01, 0.0, RC, **kw)
    assert bound.captures == 0 and bound.ruptures_per_capture == 0.0  # bound in the transient
    growth = bound.exponents[0] * bound.time
    assert -3.0 < growth < math.log(20_200 / 200) + 3.0
    assert free.exponents[0] * free.time > 100 * abs(growth) + 1000


def test_default_is_the_model_before_the_switches():
    # pinned on runs of the code before the switches existed (commit ee509b0): the
    # default is that model, event for event; naming the defaults changes nothing
    r = kac_wet_lyapunov(2, 12, 0.05, 0.1, RC, collisions=3000, seed=7)
    assert r.captures == 2049 and r.dry_contact_fraction == r.releases_per_capture == 0.0
    assert r.h_enc == pytest.approx(2.266481734231242, rel=1e-12)
    assert r.kick_term == pytest.approx(0.04834341208738365, rel=1e-12)
    assert r.bound_fraction == pytest.approx(0.05905319668130796, rel=1e-12)
    named = kac_wet_lyapunov(2, 12, 0.05, 0.1, RC, collisions=3000, seed=7,
                             bridged_captures=True, binding=True)
    assert np.array_equal(named.exponents, r.exponents)
    _, _, st = wet_kac_log(2, 12, 0.08, 0.4, RC, collisions=4000, seed=5)
    assert st.count.tolist() == [812, 3188, 806, 4227, 434, 378, 111, 812, 283, 1, 0, 0, 0]


def test_switches_change_the_normalisation_consistently():
    # with bridged_captures=False the contacts that formed no bridge are encounters too:
    # h_enc / h_all is (contacts + cores) / contacts whatever the switch
    for bc in (True, False):
        r = kac_wet_lyapunov(2, 12, 0.08, 0.4, RC, collisions=3000, seed=3,
                             bridged_captures=bc, binding=bc)
        contacts = r.captures / (1.0 - r.dry_contact_fraction)
        ratio = (contacts + r.cores_per_capture * r.captures) / contacts
        assert r.h_enc / r.h_all == pytest.approx(ratio, rel=1e-9)
        assert (r.dry_contact_fraction > 0.02) != bc and (r.bridged_capture_fraction > 0) == bc
        assert (r.releases_per_capture > 0.1) != bc and (r.bound_fraction > 0.1)


@pytest.mark.parametrize("kw,name", [({"dim": 4}, "dim"), ({"n": 1}, "n"),
                                     ({"density": 0.0}, "density"), ({"eloss": -0.1}, "eloss"),
                                     ({"rcrit": 1.0}, "rcrit"), ({"kick_every": 0}, "kick_every"),
                                     ({"collisions": 3}, "collisions")])
def test_bad_input_names_the_parameter(kw, name):
    args = {"dim": 2, "n": 8, "density": 0.05, "eloss": 0.1, "rcrit": RC,
            "collisions": 100} | kw
    with pytest.raises(ParameterError) as exc:
        kac_wet_lyapunov(args.pop("dim"), args.pop("n"), args.pop("density"),
                         args.pop("eloss"), args.pop("rcrit"), **args)
    assert exc.value.name == name


def test_without_repeated_pairs_a_pair_that_just_met_gets_no_contact():
    def repeats(repeat_pairs):
        log, _, _ = wet_kac_log(2, 4, 0.05, 0.1, 1.1, collisions=6000, seed=3,
                                repeat_pairs=repeat_pairs)
        kind, ii, jj = log[0], log[2], log[3]
        prev, count = {}, 0
        for k, i, j in zip(kind, ii, jj, strict=True):  # brute force over the log
            if k == TK.T_CAPTURE:
                count += prev.get(i) == j and prev.get(j) == i
            prev[i], prev[j] = j, i
        return count

    assert repeats(True) > 100  # a ruptured pair of 4 grains is often drawn again at once
    assert repeats(False) == 0


def _hidden_by_stepping(a, w, span=60.0, steps=600_000):
    """Brute force of the shadow test: fly the two grains back on straight lines in small
    steps and look for an overlap (sigma = 1)."""
    s = np.linspace(0.0, span, steps)
    return bool(np.min(np.sum((a[None, :] - s[:, None] * w[None, :]) ** 2, axis=1)) < 1.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_shadow_of_a_bridge_partner_matches_stepping_the_paths_back(dim):
    # grain j carries a bridge to p (|x_p - x_j| in (1, r_crit)); grain i touches j with
    # normal n.  The contact is hidden iff i, flown back, passed through p.  The kernel's
    # closed form against stepping the three straight paths back in time.
    rng = np.random.default_rng(11 + dim)
    hidden = 0
    for _ in range(300):
        vel = rng.normal(size=(3, dim))
        n = rng.normal(size=dim)
        n /= np.linalg.norm(n)
        if (vel[0] - vel[1]) @ n <= 0.0:
            n = -n  # i -> j approaching
        u = rng.normal(size=dim)
        r = u / np.linalg.norm(u) * rng.uniform(1.0, RC)
        st = WetKacState(vel)
        st.nb[0], st.bi[0], st.bj[0], st.r0[0] = 1, 1, 2, r  # bridge j = 1 -- p = 2
        st.slot[1, 2] = st.slot[2, 1] = 0
        got = _shielded(0, 1, n, st.vel, st.nb, st.bi, st.bj, st.r0, st.slot)
        # the same bridge stored the other way round (r0 = x_j - x_p) and i, j swapped
        st.bi[0], st.bj[0], st.r0[0] = 2, 1, -r
        swapped = _shielded(1, 0, -n, st.vel, st.nb, st.bi, st.bj, st.r0, st.slot)
        want = _hidden_by_stepping(-n - r, vel[0] - vel[2])
        assert got == want == swapped
        hidden += want
    assert 20 < hidden < 280  # both outcomes are exercised


def test_shielding_lengthens_the_bound_pairs_life_and_is_off_by_default():
    # a bridged pair presents the union of two cross-sections instead of their sum, so
    # fewer hits break it and its grains rattle longer; the plain model rejects nothing
    kw = dict(collisions=40_000, seed=3)
    plain = wet_kac_log(2, 12, 0.03, 0.1, RC, **kw)[2]
    shield = wet_kac_log(2, 12, 0.03, 0.1, RC, shielding=True, **kw)[2]
    assert plain.count[C_SHIELDED] == 0
    assert shield.count[C_SHIELDED] > 100
    cores = [st.count[1] / st.count[0] for st in (plain, shield)]  # C_CORE / C_CAPTURE
    assert cores[1] > 1.15 * cores[0]


def _theory_kinetic(*extra):
    import json

    from typer.testing import CliRunner

    from wetgas.cli.main import app

    args = ["theory", "kse", "--dim", "2", "--eps", "0.1", "--rcrit", "1.1", "--accuracy",
            "fast", "--stretching", "kinetic", *extra, "--json"]
    res = CliRunner().invoke(app, args)
    return res, (json.loads(res.stdout) if res.exit_code == 0 else None)


def test_theory_kse_kinetic_is_the_shadowed_wet_kac_process():
    # the CLI's prediction is this process' wet - dry increment (thermostat term in with
    # rescale, as `wetgas lyapunov --thermostat rescale` measures; out with none) on the
    # simulations' dry gas
    from wetgas.theory.dry_reference import dry_reference

    res, out = _theory_kinetic("--density", "0.05", "--kac-n", "6", "--kac-collisions",
                               "2000", "--seed", "2")
    assert res.exit_code == 0, res.output
    assert out["kinetic_clusters"] == "compact"  # the default (docs/kse-map.md)
    kw = dict(collisions=2000, seed=2, shielding=True, repeat_pairs=False, clusters="compact")
    wet = kac_wet_lyapunov(2, 6, 0.05, 0.1, RC, **kw)
    dry = kac_wet_lyapunov(2, 6, 0.05, 0.0, RC, **kw)
    ref = dry_reference(2, 0.05)[0]
    assert out["h_per_encounter_kinetic"] == wet.h_enc
    assert out["kinetic_wet_increment"] == wet.h_enc - dry.h_enc
    assert out["h_per_encounter"] == pytest.approx(ref + wet.h_enc - dry.h_enc, abs=1e-12)
    assert out["kinetic_shielded_fraction"] == wet.shielded_fraction > 0
    assert out["kinetic_collisions_per_capture"] == 1.0 + wet.cores_per_capture
    _, cold = _theory_kinetic("--density", "0.05", "--kac-n", "6", "--kac-collisions",
                              "2000", "--seed", "2", "--thermostat", "none")
    assert cold["kinetic_wet_increment"] == pytest.approx(
        wet.h_enc - wet.kick_term - dry.h_enc, abs=1e-12)
    _, tree = _theory_kinetic("--density", "0.05", "--kac-n", "6", "--kac-collisions",
                              "2000", "--seed", "2", "--clusters", "tree")
    tw = kac_wet_lyapunov(2, 6, 0.05, 0.1, RC, **{**kw, "clusters": "tree"})
    assert tree["h_per_encounter_kinetic"] == tw.h_enc != wet.h_enc
    _, dry_only = _theory_kinetic("--eps", "0", "--density", "0.05", "--kac-n", "6")
    assert dry_only["h_per_encounter"] == ref and dry_only["kinetic_wet_increment"] == 0.0
    res, _ = _theory_kinetic("--kac-n", "6")  # a prediction at one state needs its density
    assert res.exit_code == 2 and "--density" in res.stderr


@pytest.mark.slow
def test_kinetic_prediction_matches_a_measured_wet_gas():
    # validation, not a re-evaluation: an EDMD tangent run of the wet gas (2-D, N = 36,
    # n sigma^2 = 0.0255, E/T = 0.1, rescaling thermostat) against the kinetic process at
    # the same state, within the 3 % the docs claim (docs/kse-map.md) and the two errors
    import json

    from typer.testing import CliRunner

    from wetgas.cli.main import app

    res = CliRunner().invoke(app, [
        "lyapunov", "--dim", "2", "--n", "36", "--density", "0.0255", "--model", "minimal",
        "--eloss", "0.1", "--rcrit", "1.1", "--temperature", "1", "--thermostat", "rescale",
        "--k", "72", "--transient", "4000", "--collisions", "40000", "--seed", "3", "--json"])
    assert res.exit_code == 0, res.output
    m = json.loads(res.stdout)
    _, k = _theory_kinetic("--density", "0.0255", "--kac-n", "36", "--seed", "3")
    tol = 0.03 * m["h_per_encounter"] + 2.0 * math.hypot(m["h_per_encounter_error"],
                                                         k["h_per_encounter_error"])
    assert abs(k["h_per_encounter"] - m["h_per_encounter"]) < tol
