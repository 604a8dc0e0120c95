"""The Kac-process tangent dynamics: the N = 2 Lorentz-gas limit in closed form, the
symplectic structure of the full spectrum, the precision guard and bad input."""

import math

import numpy as np
import pytest

from wetgas.analysis.kac_lyapunov import kac_lyapunov, lorentz_limit
from wetgas.errors import ParameterError


@pytest.mark.parametrize("dim", [2, 3])
def test_two_grains_are_the_dilute_random_lorentz_gas(dim):
    # the relative motion reflects off a sphere of radius sigma with exponential flights;
    # Sinai's curvature argument gives the exponents up to O((sigma / l) ln(l / sigma)),
    # here 1.6e-4 * 9 = 1.4e-3 (3-D), whose measured coefficient is 2.8 (n = 1e-2, 1e-3)
    density = 1e-4
    r = kac_lyapunov(dim, 2, density, collisions=30_000, seed=7,
                     qr_every=1 if dim == 2 else 3)
    per_collision, err = 2 * r.h_per_collision, 2 * r.h_per_collision_error
    ell = 2.0 / ((2.0 if dim == 2 else math.pi) * density)
    bound = 5.0 * math.log(ell) / ell
    assert r.exponents.size == dim - 1 and np.all(r.exponents > 0)
    assert abs(per_collision - lorentz_limit(dim, density)) < 3 * err + bound
    # sharp enough to see a wrong constant (1 - C = 0.42 in 2-D, 2 ln 2 = 1.39 in 3-D)
    assert err < 0.05


def test_the_full_spectrum_pairs_and_has_2d_plus_2_zeros():
    # elastic collisions and free flights are symplectic: lambda_i + lambda_(2DN+1-i) = 0,
    # and momentum, energy, the two translations and the time shift give 2 D + 2 zeros
    D, N = 2, 5
    r = kac_lyapunov(D, N, 0.01, collisions=20_000, k=2 * D * N, seed=3)
    lam, err = r.exponents, r.exponent_errors
    pairs = lam + lam[::-1]
    assert np.all(np.abs(pairs[: D * N]) < 4 * (err + err[::-1])[: D * N] + 1e-6)
    order = np.argsort(np.abs(lam))
    zeros, rest = lam[order[: 2 * D + 2]], lam[order[2 * D + 2:]]
    assert np.all(np.abs(zeros) < 1e-3 * lam[0])
    assert np.all(np.abs(rest) > 0.02 * lam[0])
    assert abs(lam.sum()) < 1e-8 * lam[0]


def test_the_positive_exponents_sum_to_h_and_the_guard_halves_segments():
    r = kac_lyapunov(2, 6, 0.001, collisions=3000, qr_every=40, max_spread=10, seed=1)
    assert r.redone > 0 and r.worst_spread <= 10
    free = kac_lyapunov(2, 6, 0.001, collisions=3000, seed=1)
    assert free.worst_spread <= 30 and free.qr_every >= 1
    # same process, same seed, different QR intervals: the same exponents within errors
    h, e = r.h_per_collision, r.h_per_collision_error
    assert abs(h - free.h_per_collision) < 4 * math.hypot(e, free.h_per_collision_error)


@pytest.mark.parametrize("kw, name", [({"dim": 4}, "dim"), ({"n": 1}, "n"),
                                      ({"density": 0.0}, "density"),
                                      ({"collisions": 3}, "collisions"),
                                      ({"k": 0}, "k"), ({"qr_every": 0}, "qr_every"),
                                      ({"max_spread": 40.0}, "max_spread")])
def test_bad_input_names_the_parameter(kw, name):
    args = {"dim": 2, "n": 4, "density": 0.01, "collisions": 100} | kw
    with pytest.raises(ParameterError) as exc:
        kac_lyapunov(args.pop("dim"), args.pop("n"), args.pop("density"), **args)
    assert exc.value.name == name


def test_theory_kse_with_kac_stretching_adds_the_analytic_wet_increment():
    import json

    from typer.testing import CliRunner

    from wetgas.cli.main import app
    from wetgas.theory.kse import QUADRATURES, kse_coefficients

    args = ["theory", "kse", "--dim", "2", "--eps", "0.1", "--rcrit", "1.1", "--accuracy",
            "fast", "--stretching", "kac", "--kac-n", "6", "--kac-collisions", "3000",
            "--seed", "4", "--json"]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    direct = kac_lyapunov(2, 6, out["kac_density"], collisions=3000, seed=4,
                          repeat_pairs=False)
    assert out["B_dry_kac"] == direct.b_estimate  # the same Monte Carlo, reproducibly
    q = QUADRATURES["fast"]
    wet = kse_coefficients(2, 0.1, 1.1, quadrature=q).B
    dry = kse_coefficients(2, 0.0, 1.1, quadrature=q).B
    assert out["wet_increment_analytic"] == pytest.approx(wet - dry, abs=1e-12)
    assert out["B"] == pytest.approx(direct.b_estimate + wet - dry, abs=out["B_error"])


def test_theory_kse_kac_with_density_adds_the_wet_kac_process():
    import json

    from typer.testing import CliRunner

    from wetgas.analysis.kac_wet import kac_wet_lyapunov
    from wetgas.cli.main import app

    args = ["theory", "kse", "--dim", "2", "--eps", "0.1", "--rcrit", "1.1", "--accuracy",
            "fast", "--density", "0.05", "--stretching", "kac", "--kac-n", "6",
            "--kac-collisions", "2000", "--seed", "2", "--json"]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    r = kac_wet_lyapunov(2, 6, 0.05, 0.1, 1.1, collisions=2000, seed=2)
    assert out["h_per_collision_kac_wet"] == r.h_enc - r.kick_term  # thermostat term out
    assert out["h_per_collision_kac_wet_error"] == r.h_enc_error > 0
    bad = CliRunner().invoke(app, args + ["--model", "extended"])  # no wet Kac staircase
    assert bad.exit_code == 2 and "--model" in bad.stderr


def test_without_repeated_pairs_no_pair_collides_twice_in_a_row():
    from wetgas.analysis.chaos import _kac_kernel

    def repeats(no_repeat):
        rng = np.random.default_rng(5)
        vel = rng.normal(size=(4, 2))
        last = np.full(4, -1, dtype=np.int64)
        _, ij, *_ = _kac_kernel(vel, 4000, 0.01, rng, 2, last, no_repeat)
        prev = {}
        count = 0
        for i, j in ij:  # brute force over the log: did i and j last meet each other?
            count += prev.get(i) == j and prev.get(j) == i
            prev[i], prev[j] = j, i
        return count

    assert repeats(False) > 200  # ~1/3 of the collisions of 4 grains repeat a pair
    assert repeats(True) == 0


def test_the_repeated_pairs_of_a_small_pool_lower_b():
    # the plain Kac process re-draws the pair that has just collided (a fresh impact
    # parameter), which a real gas cannot do; without it B is higher (0.68 against
    # 0.635 at N = 16), with it B approaches the same value only as N grows
    kw = dict(collisions=12_000, seed=2)
    plain = kac_lyapunov(2, 8, 1e-3, **kw)
    fixed = kac_lyapunov(2, 8, 1e-3, repeat_pairs=False, **kw)
    err = math.hypot(plain.h_per_collision_error, fixed.h_per_collision_error)
    assert fixed.b_estimate - plain.b_estimate > 5 * err
