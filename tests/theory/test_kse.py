"""KSE coefficients A_D, B_D: quadrature vs scipy.quad, Monte Carlo of the ensemble, limits."""

import math

import numpy as np
import pytest
from scipy import integrate

from wetgas.errors import ParameterError
from wetgas.models import bridge, critical, orbits
from wetgas.theory import kse, pair, velocity


def _a_quad(D, eps, rc, measure="paper", model="minimal"):
    """A_D by scipy.quad over b, the speed integral as a second quad (no gammainc)."""
    m = bridge.model_from_name(model, rc)
    p = D - 1 if measure == "paper" else D
    z = math.gamma((p + 1) / 2) / 2  # int_0^inf u^p e^(-u^2) du

    def inner(b):
        uc = math.sqrt(eps) * float(critical.v_crit(m, b))
        if not np.isfinite(uc) or uc > 12:
            return 1.0
        return integrate.quad(lambda u: u**p * math.exp(-u * u), 0, uc, epsabs=1e-15,
                              epsrel=1e-13)[0] / z

    pts = [1 - 10.0**-k for k in range(1, 13)] if rc == 1.0 else None
    pb = integrate.quad(lambda b: (D - 1) * b ** (D - 2) * inner(b), 0, 1, epsabs=1e-14,
                        epsrel=1e-12, limit=400, points=pts)[0]
    return (D - 1) / 2 + pb / 2


@pytest.mark.parametrize("D,eps,rc,measure", [
    (2, 0.01, 1.0, "paper"), (2, 0.5, 1.0, "paper"), (2, 2.0, 1.3, "paper"),
    (3, 0.05, 1.0, "paper"), (3, 1.0, 1.1, "flux"), (2, 0.2, 1.0001, "flux"),
    (4, 0.3, 2.0, "paper"),
])
def test_leading_coefficient_1e8_vs_quad(D, eps, rc, measure):
    a = kse.leading_coefficient(D, eps, rc, measure=measure)
    assert a == pytest.approx(_a_quad(D, eps, rc, measure), rel=1e-8)


def test_leading_coefficient_squarewell_equals_minimal_and_extended_vs_quad():
    assert kse.leading_coefficient(2, 0.4, 1.5, "squarewell") == pytest.approx(
        kse.leading_coefficient(2, 0.4, 1.5, "minimal"), rel=1e-14)
    # extended: v_crit by numerical maximisation, graded rule vs scipy.quad
    a = kse.leading_coefficient(3, 0.4, 1.5, "extended", "paper")
    assert a == pytest.approx(_a_quad(3, 0.4, 1.5, "paper", "extended"), rel=1e-8)


def test_d2_closed_form_vs_general_code_and_quad():
    for eps, rc in [(0.1, 1.0), (1.5, 1.2), (0.02, 2.0)]:
        f = lambda x: 1.0 / (1.0 - x * x / rc**2)
        pts = [1 - 10.0**-k for k in range(1, 13)] if rc == 1.0 else None
        ref = 1 - 0.5 * integrate.quad(lambda x: math.exp(-eps * f(x)) if x < 1 else 0.0, 0, 1,
                                       epsabs=1e-15, epsrel=1e-13, limit=400, points=pts)[0]
        assert kse.a2_closed_form(eps, rc) == pytest.approx(ref, rel=1e-10)
        assert kse.leading_coefficient(2, eps, rc, convention="paper") == pytest.approx(
            ref, rel=1e-10)


def test_leading_coefficient_vectorised_and_dry_limit():
    eps = np.array([[0.0, 0.1], [1.0, 3.0]])
    rc = np.array([1.0, 1.5])
    A = kse.leading_coefficient(3, eps, rc)
    assert A.shape == (2, 2)
    assert A[0, 0] == 1.0
    for i in range(2):
        for j in range(2):
            assert A[i, j] == pytest.approx(kse.leading_coefficient(3, eps[i, j], rc[j]), 1e-15)
    for D in (2, 3, 5):
        assert kse.leading_coefficient(D, 1e-12, 1.7) == pytest.approx((D - 1) / 2, abs=1e-10)
        assert kse.leading_coefficient(D, 0.0, 1.0) == (D - 1) / 2
    # A grows with eps and, at fixed eps, falls with r_crit (the paper's Fig. LeadingT)
    a = kse.leading_coefficient(2, np.linspace(0.01, 3, 30), 1.0)
    assert np.all(np.diff(a) > 0)
    assert kse.leading_coefficient(2, 0.5, 2.0) < kse.leading_coefficient(2, 0.5, 1.0)


@pytest.mark.parametrize("D,eps,rc,model,measure", [
    (2, 0.5, 1.0, "minimal", "paper"), (3, 1.0, 1.3, "extended", "paper"),
    (2, 0.8, 1.2, "minimal", "flux"),
])
def test_bound_probability_monte_carlo(D, eps, rc, model, measure):
    # sample the full pair ensemble (vectors v1, v2 and b); bound iff orbits.is_bound, an
    # independent criterion (orbit quadrature) from v_crit and gammainc
    s = pair.sample_pair_ensemble(100_000, D, measure, seed=21)
    u = np.linalg.norm(s["v1"] - s["v2"], axis=1) / 2.0  # u = v sqrt(m / 4T), T = 1
    w = u / math.sqrt(eps)
    bound = orbits.is_bound(bridge.model_from_name(model, rc), s["b"], w)
    p = bound.mean()
    pb = kse.bound_probability(D, eps, rc, model, measure)
    assert abs(p - pb) < 4 * math.sqrt(pb * (1 - pb) / u.size)


def test_constants_from_their_definitions():
    for D in (2, 3, 4, 6):
        n = 0.013
        l = pair.mean_free_path(n, D)
        mean_ln_b = integrate.quad(lambda b: (D - 1) * b ** (D - 2) * math.log(b), 0, 1,
                                   epsabs=1e-14, epsrel=1e-14)[0]
        # (D-1) ln(l/sigma) - (D-2) <ln b> = -(D-1) ln(n sigma^D) - C_D
        assert kse.c_constant(D) == pytest.approx(
            -((D - 1) * math.log(l) - (D - 2) * mean_ln_b + (D - 1) * math.log(n)), abs=1e-11)
        lp = pair.bound_pair_mean_free_path(n, D)
        assert kse.c_tilde_constant(D) == pytest.approx(-math.log(n * lp), abs=1e-12)
    assert kse.c_constant(2) == pytest.approx(1.5 * math.log(2), abs=1e-15)


def test_transverse_factor_of_paper_matrix_is_eps_to_d_minus_2():
    # det of the paper's M' (its Eq. for M') at random entries: (1 + X th_b) eps^(D-2)
    # (cos th + X/b sin th)^(D-2), i.e. the log carries (D-2) ln eps_v: c_eps = 1
    rng = np.random.default_rng(4)
    for D in (3, 4, 5):
        th, e, tv, tb, X, b, v = rng.uniform(0.2, 0.9, size=7)
        M = np.zeros((D, D))
        M[0, 0] = math.cos(th) / e - e * v * tv * math.sin(th)
        M[0, 1] = -(1 + X * tb) * e * math.sin(th)
        M[1, 0] = math.sin(th) / e + e * v * tv * math.cos(th)
        M[1, 1] = (1 + X * tb) * e * math.cos(th)
        for k in range(2, D):
            M[k, k] = e * (math.cos(th) + X / b * math.sin(th))
        expect = (1 + X * tb) * e ** (D - 2) * (math.cos(th) + X / b * math.sin(th)) ** (D - 2)
        assert np.linalg.det(M) == pytest.approx(expect, rel=1e-12)


def test_dry_b2_paper_value_and_exact_pieces():
    r = kse.kse_coefficients(2, 0.0, 1.0, quadrature=kse.ACCURATE, convention="paper")
    assert r.A == 0.5 and r.P_bound == 0.0
    assert r.terms["log_dtheta_db_scatt"] == pytest.approx(1.0, abs=1e-9)  # exactly 1
    assert r.B == pytest.approx(kse.dry_b_coefficient_2d(), abs=1e-9)
    assert r.B == pytest.approx(-0.528, abs=5e-4)  # the paper: -0.52(8)


def test_dry_b3_exact():
    # D = 3 dry: <ln|theta_b|> = ln 2 + 1/2, <ln|sin theta|> = <ln(2 b sqrt(1-b^2))> = ln 2 - 1
    for measure in ("paper", "flux"):
        r = kse.kse_coefficients(3, 0.0, 1.4, measure=measure, quadrature=kse.ACCURATE)
        lx = pair.free_distance_stats(3, measure).mean_log
        exact = 0.5 * (-kse.c_constant(3) + 2 * lx + math.log(2) + 0.5 + math.log(2) - 1)
        assert r.B == pytest.approx(exact, abs=1e-9)
        assert kse.kse_coefficients(3, 0.0, 1.4, measure=measure).B == pytest.approx(
            exact, abs=1e-4)


def test_b_fast_vs_accurate_and_bound_term_vs_quad():
    eps, rc = 0.3, 1.2
    fast = kse.kse_coefficients(2, eps, rc, convention="paper")
    acc = kse.kse_coefficients(2, eps, rc, quadrature=kse.ACCURATE, convention="paper")
    med = kse.kse_coefficients(2, eps, rc, quadrature=kse.MEDIUM, convention="paper")
    # documented accuracy (kse_coefficients docstring): FAST worst 2.1e-3, MEDIUM 7e-4
    assert abs(fast.B - acc.B) < 2.1e-3
    assert abs(med.B - acc.B) < min(7e-4, abs(fast.B - acc.B))
    # <ln(v/V)>_bound = <ln v; bound> - P_bound psi(1)/2, v = 2u: 2-D quad
    m = bridge.minimal(rc)

    def inner(b):
        uc = math.sqrt(eps) * float(critical.v_crit(m, b))
        return integrate.quad(lambda u: math.log(2 * u) * 2 * u * math.exp(-u * u), 0, uc,
                              epsabs=1e-13)[0]

    lv = integrate.quad(inner, 0, 1, epsabs=1e-12)[0]
    ref = lv - acc.P_bound * (-np.euler_gamma / 2)
    assert acc.terms["log_v_over_V_bound"] == pytest.approx(ref, abs=1e-8)


def test_scattering_average_vs_monte_carlo():
    # <ln sigma|theta_b|>_scatt by sampling the ensemble and evaluating orbits directly
    D, eps, rc = 2, 0.5, 1.2
    m = bridge.minimal(rc)
    s = pair.sample_pair_ensemble(40_000, D, seed=8)
    w = np.linalg.norm(s["v1"] - s["v2"], axis=1) / 2 / math.sqrt(eps)
    sc = ~orbits.is_bound(m, s["b"], w)
    vals = np.zeros(w.size)
    vals[sc] = np.log(np.abs(orbits.dtheta_db(m, s["b"][sc], w[sc])))
    r = kse.kse_coefficients(D, eps, rc, quadrature=kse.ACCURATE, convention="paper")
    assert abs(vals.mean() - r.terms["log_dtheta_db_scatt"]) < 4 * vals.std() / math.sqrt(w.size)


def test_c_eps_selects_the_log_eps_coefficient():
    a = kse.kse_coefficients(3, 0.4, 1.1)
    assert a.c_eps == kse.C_EPS_DERIVED
    p = kse.kse_coefficients(3, 0.4, 1.1, c_eps=kse.C_EPS_PAPER)
    assert a.terms["log_eps_scatt"] < 0
    assert a.B - p.B == pytest.approx(0.5 * 0.5 * a.terms["log_eps_scatt"], rel=1e-12)
    assert kse.kse_coefficients(2, 0.4, 1.1, c_eps=0.5).B == kse.kse_coefficients(2, 0.4, 1.1).B


def test_h_per_collision():
    r = kse.kse_coefficients(2, 0.2, 1.0)
    h = kse.h_per_collision(2, 0.2, 1.0, 0.01)
    assert h == pytest.approx(-r.A * math.log(0.01) + r.B, rel=1e-14)
    with pytest.raises(ParameterError, match="density"):
        kse.h_per_collision(2, 0.2, 1.0, 0.0)


def test_velocity_laws_plug_in():
    D, eps, rc = 3, 0.5, 1.2
    ref = kse.leading_coefficient(D, eps, rc, convention="paper")
    # a user density equal to the Maxwell one (u^(D-1) e^(-u^2)) reproduces it
    user = velocity.RelativeSpeedDensity(D, lambda u: u**2 * np.exp(-u * u))
    assert kse.leading_coefficient(D, eps, rc, velocity=user) == pytest.approx(ref, rel=1e-9)
    # Sonine with a2 = 0 is Maxwell; its cdf is the integral of its pdf
    assert kse.leading_coefficient(D, eps, rc, velocity=velocity.Sonine(D, 0.0)) == (
        pytest.approx(ref, rel=1e-14))
    son = velocity.Sonine(D, 0.2, "flux")
    cdf = integrate.quad(son.pdf, 0, 1.3)[0]
    assert son.cdf(1.3) == pytest.approx(cdf, abs=1e-12)
    assert integrate.quad(son.pdf, 0, np.inf)[0] == pytest.approx(1.0, abs=1e-12)
    # Maxwell samples: within the sampling error
    v = np.random.default_rng(1).normal(size=(3000, D))
    law = velocity.VelocitySamples(v, n_pairs=100_000, seed=3)
    pb = 2 * (kse.leading_coefficient(D, eps, rc, velocity=law, convention="paper") - 1.0)
    pref = 2 * (ref - 1.0)
    assert abs(pb - pref) < 4 * math.sqrt(pref * (1 - pref) / 3000) + 0.005
    with pytest.raises(ParameterError, match="velocity"):
        kse.leading_coefficient(2, eps, rc, velocity=user)


def test_samples_b_coefficient_close_to_maxwell():
    v = np.random.default_rng(5).normal(size=(1500, 2))
    law = velocity.VelocitySamples(v, n_pairs=4000, seed=1)
    r = kse.kse_coefficients(2, 0.3, 1.2, velocity=law, convention="paper")
    ref = kse.kse_coefficients(2, 0.3, 1.2, convention="paper")
    assert abs(r.B - ref.B) < 0.05
    assert abs(law.mean_log_free_ratio - pair.free_distance_stats(2).mean_log_ratio) < 0.03


def test_invalid_inputs():
    with pytest.raises(ParameterError, match="eps"):
        kse.leading_coefficient(2, -0.1, 1.0)
    with pytest.raises(ParameterError, match="r_crit"):
        kse.leading_coefficient(2, 0.1, 0.9)
    with pytest.raises(ParameterError, match="model"):
        kse.leading_coefficient(2, 0.1, 1.2, model="wet")
    with pytest.raises(ParameterError, match="measure"):
        kse.kse_coefficients(2, 0.1, 1.2, measure="lab")
    with pytest.raises(ParameterError, match="r_crit"):
        kse.leading_coefficient(2, 0.1, 1.2, model=bridge.minimal(1.5))
    with pytest.raises(ParameterError, match="quadrature"):
        kse.kse_coefficients(2, 0.1, 1.2, quadrature="fine")


def test_gammainc_form_matches_paper_integral():
    # the paper's Eq. for A_D: (D-1)/Gamma(D/2) (m/4T)^(D/2) int db b^(D-2) int dv v^(D-1)
    # e^(-m v^2/4T), written with v (not u) and integrated by quad, without gammainc
    D, eps, rc = 3, 0.7, 1.0
    m = bridge.minimal(rc)
    full = 2 ** (D - 1) * math.gamma(D / 2)
    inner = lambda b: min(full, integrate.quad(
        lambda v: v ** (D - 1) * math.exp(-v * v / 4), 0,
        2 * math.sqrt(eps) * float(critical.v_crit(m, b)), epsabs=1e-14, epsrel=1e-13)[0])
    val = integrate.quad(lambda b: b ** (D - 2) * inner(b), 0, 1, limit=400, epsabs=1e-14,
                         epsrel=1e-12, points=[1 - 10.0**-k for k in range(1, 13)])[0]
    a_paper = (D - 1) / 2 + (D - 1) / math.gamma(D / 2) * 0.25 ** (D / 2) * val
    assert kse.leading_coefficient(D, eps, rc, "minimal", "paper") == pytest.approx(
        a_paper, rel=1e-8)


def test_sonine_relative_density_first_order_by_quadrature():
    # relative-speed density of the Sonine product f(c1) f(c2), integrated over the CM by
    # Gauss-Hermite (D = 2), vs the law's first-order form; the difference is O(a2^2)
    D, a2 = 2, 1e-3
    S2 = lambda x: x * x / 2 - (D + 2) * x / 2 + D * (D + 2) / 8
    f = lambda c2: np.exp(-c2) / np.pi * (1 + a2 * S2(c2))  # c = v sqrt(m/2T), normalised
    x, w = np.polynomial.hermite.hermgauss(60)
    law = velocity.Sonine(D, a2)
    for g in (0.3, 1.0, 2.2):  # g = |c1 - c2| = sqrt(2) u
        # C = (c1 + c2)/2 = (X, Y); c1 = C + g e_x/2, c2 = C - g e_x/2; weight e^{-2 C^2}
        X, Y = np.meshgrid(x / math.sqrt(2), x / math.sqrt(2), indexing="ij")
        W = np.outer(w, w) / 2 * np.exp(2 * (X * X + Y * Y))
        dens = np.sum(W * f((X + g / 2) ** 2 + Y * Y) * f((X - g / 2) ** 2 + Y * Y))
        # density of the vector g is dens (Jacobian 1); of u = g/sqrt2 in 2-D: 2 pi g dens
        pdf_u = 2 * math.pi * g * dens * math.sqrt(2)
        assert law.pdf(g / math.sqrt(2)) == pytest.approx(pdf_u, abs=5 * a2**2)


# -- the bound time t3 (bound_time = 'paper' | 'log-mean' | 'kinetic') -----------------------
def _chi_mean(D):
    return math.sqrt(2) * math.exp(math.lgamma((D + 1) / 2) - math.lgamma(D / 2))


@pytest.mark.parametrize("D", [2, 3])
def test_mean_relative_speed_vs_hypergeometric_and_monte_carlo(D):
    from scipy.special import hyp1f1

    s = np.array([0.0, 1e-6, 3e-5, 0.4, 1.0, 2.5, 7.0, 30.0])
    g = kse.mean_relative_speed(D, s)
    # non-central chi mean: sqrt2 Gamma((D+1)/2)/Gamma(D/2) 1F1(-1/2; D/2; -s^2/2)
    ref = _chi_mean(D) * hyp1f1(-0.5, D / 2, -s * s / 2)
    assert np.allclose(g, ref, rtol=1e-12, atol=0)
    assert g[0] == pytest.approx(_chi_mean(D), rel=1e-14)  # <|v3|>
    rng = np.random.default_rng(17)
    v3 = rng.normal(size=(400_000, D))
    for si in (0.0, 0.7, 2.0):
        d = np.linalg.norm(v3 - np.eye(D)[0] * si, axis=1)
        assert abs(d.mean() - kse.mean_relative_speed(D, si)) < 4 * d.std() / math.sqrt(d.size)


def test_kinetic_constant_and_rate_from_their_definitions():
    from scipy.special import hyp1f1

    for D in (2, 3):
        # <ln g(|V|)>, |V| chi-distributed with scale 1/sqrt2, by quad on the 1F1 form
        dens = lambda s, d=D: 2 * s ** (d - 1) * math.exp(-s * s) / math.gamma(d / 2)
        lng = lambda s, d=D: math.log(_chi_mean(d) * hyp1f1(-0.5, d / 2, -s * s / 2))
        mean_lng = integrate.quad(lambda s: dens(s) * lng(s), 0, np.inf, epsabs=1e-13)[0]
        mean_lnv = integrate.quad(lambda s: dens(s) * math.log(s), 0, np.inf,
                                  epsabs=1e-13)[0]
        s_prime = pair.dimer_cross_section_ratio(D) * (2.0 if D == 2 else math.pi)
        assert kse.dimer_cross_section(D) == pytest.approx(s_prime, rel=1e-14)
        expect = math.log(s_prime) + mean_lng + np.euler_gamma - mean_lnv
        assert kse.kinetic_bound_constant(D) == pytest.approx(expect, abs=1e-10)
        # the rate: finite at V = 0, -> n S' V at large V
        n = 0.02
        assert kse.bound_pair_collision_rate(D, n, 0.0) == pytest.approx(
            n * s_prime * _chi_mean(D), rel=1e-14)
        assert kse.bound_pair_collision_rate(D, n, 1e3) == pytest.approx(n * s_prime * 1e3,
                                                                          rel=1e-5)
    assert kse.dimer_cross_section(2) == pytest.approx(2 + 2 / math.pi, rel=1e-14)


def _thinned_kinetic_t3(rng, V, rate_scale):
    """t3 ~ first hit of a Poisson stream of third particles, intensity
    rate_scale |V - v3| f(v3) dv3 dt (f Maxwell), by thinning: proposals with intensity
    rate_scale (|V| + |v3|) f(v3), accepted with probability |V - v3| / (|V| + |v3|).
    No mean relative speed is computed: the exponential law and its rate come out."""
    n, D = V.shape
    speed = np.linalg.norm(V, axis=1)
    mean_v3 = _chi_mean(D)
    lam = rate_scale * (speed + mean_v3)
    t = np.zeros(n)
    out = np.full(n, np.nan)
    todo = np.arange(n)
    while todo.size:
        k = todo.size
        t[todo] += rng.exponential(1.0 / lam[todo])
        # the mark: v3 from f with prob |V|/(|V| + <|v3|>), else from |v3| f / <|v3|>
        plain = rng.uniform(size=k) < speed[todo] / (speed[todo] + mean_v3)
        v3 = rng.normal(size=(k, D))
        radius = np.linalg.norm(rng.normal(size=(k, D + 1)), axis=1)  # chi_(D+1)
        biased = v3 / np.linalg.norm(v3, axis=1)[:, None] * radius[:, None]
        v3 = np.where(plain[:, None], v3, biased)
        rel = np.linalg.norm(V[todo] - v3, axis=1)
        acc = rng.uniform(size=k) * (speed[todo] + np.linalg.norm(v3, axis=1)) < rel
        out[todo[acc]] = t[todo[acc]]
        todo = todo[~acc]
    return out


@pytest.mark.parametrize("D,eps,rc", [(2, 1.0, 1.2), (3, 2.0, 1.5)])
def test_bound_time_terms_vs_monte_carlo(D, eps, rc):
    """<ln sigma|dtheta_bound/db|>_bound = <ln(v t3 / sigma)>_bound sampled directly: pairs
    from the ensemble, bound by orbits.is_bound, t3 exponential with the paper's rate V/l'
    ('log-mean'), by thinning a third-particle stream ('kinetic'), or t3 = l'/V ('paper');
    n sigma^D = 1 so that the ln(n sigma^D) part vanishes."""
    rng = np.random.default_rng(99)
    s = pair.sample_pair_ensemble(200_000, D, seed=31)
    vrel = np.linalg.norm(s["v1"] - s["v2"], axis=1)
    V = 0.5 * (s["v1"] + s["v2"])
    bound = orbits.is_bound(bridge.minimal(rc), s["b"], vrel / 2 / math.sqrt(eps))
    vb, Vb = vrel[bound], V[bound]
    Vs = np.linalg.norm(Vb, axis=1)
    for dimer in kse.DIMERS:
        # l' and S' with this dimer cross-section: the paper's l' scaled by (5/4)^(D-1) / ratio
        lp = pair.bound_pair_mean_free_path(1.0, D) * 1.25 ** (D - 1) / {
            "paper": 1.25 ** (D - 1), "exact": pair.dimer_cross_section_ratio(D)}[dimer]
        samples = {
            "paper": np.log(vb * lp / Vs),
            "log-mean": np.log(vb * rng.exponential(lp / Vs)),
            "kinetic": np.log(vb * _thinned_kinetic_t3(rng, Vb,
                                                       kse.dimer_cross_section(D, dimer))),
        }
        for bt, x in samples.items():
            full = np.zeros(vrel.size)
            full[bound] = x
            r = kse.kse_coefficients(D, eps, rc, "minimal", "paper", bound_time=bt,
                                     dimer=dimer, quadrature=kse.MEDIUM)
            assert r.bound_time == bt and r.dimer == dimer
            err = full.std() / math.sqrt(full.size)
            assert abs(full.mean() - r.terms["log_dtheta_db_bound"]) < 4 * err, (bt, dimer)


def test_bound_time_shifts_and_a_unchanged():
    for D, eps, rc, model in [(2, 0.5, 1.1, "minimal"), (3, 1.0, 1.3, "extended")]:
        r = {bt: kse.kse_coefficients(D, eps, rc, model, "paper", bound_time=bt)
             for bt in kse.BOUND_TIMES}
        pb = r["paper"].P_bound
        assert r["kinetic"].B == kse.kse_coefficients(D, eps, rc, model, "paper").B
        r = {bt: kse.kse_coefficients(D, eps, rc, model, "paper", bound_time=bt,
                                      dimer="paper") for bt in kse.BOUND_TIMES}
        assert r["paper"].B == kse.kse_coefficients(D, eps, rc, model, "paper",
                                                    bound_time="paper", dimer="paper").B
        assert r["log-mean"].B - r["paper"].B == pytest.approx(-np.euler_gamma * pb / 2,
                                                               rel=1e-12)
        assert r["kinetic"].B - r["paper"].B == pytest.approx(
            (kse.c_tilde_constant(D) - kse.kinetic_bound_constant(D, "paper")) * pb / 2,
            rel=1e-12)
        for bt in kse.BOUND_TIMES:
            assert r[bt].A == r["paper"].A
        if D == 2:
            r_min_kin = r["kinetic"]
    h = kse.h_per_collision(2, 0.5, 1.1, 0.01, measure="paper", bound_time="kinetic",
                            dimer="paper")
    assert h == pytest.approx(-r_min_kin.A * math.log(0.01) + r_min_kin.B, rel=1e-14)
    # dry: no bound pairs, nothing changes
    assert kse.kse_coefficients(2, 0.0, 1.2, bound_time="kinetic").B == (
        kse.kse_coefficients(2, 0.0, 1.2).B)


def test_kinetic_bound_time_with_velocity_samples():
    v = np.random.default_rng(6).normal(size=(1500, 2))
    law = velocity.VelocitySamples(v, n_pairs=4000, seed=2)
    r = kse.kse_coefficients(2, 0.5, 1.2, velocity=law, bound_time="kinetic")
    ref = kse.kse_coefficients(2, 0.5, 1.2, measure="paper", bound_time="kinetic")
    assert abs(r.terms["log_dtheta_db_bound"] - ref.terms["log_dtheta_db_bound"]) < 0.05
    # the samples' own V per pair: a direct sum over the bound sampled pairs
    uc = math.sqrt(0.5) * kse._w_crit(bridge.minimal(1.2), kse._b_rule_coarse(2)[0])
    vals = np.log(2 * law.u) - np.log(kse.mean_relative_speed(2, law.V))
    direct = np.array([np.sum(law.weights * vals * (law.u < c)) for c in uc])
    assert np.allclose(kse._samples_log_v_over_g(law, uc), direct, rtol=1e-12, atol=1e-14)


def test_bound_time_invalid():
    with pytest.raises(ParameterError, match="bound_time"):
        kse.kse_coefficients(2, 0.1, 1.2, bound_time="mean")
    with pytest.raises(ParameterError, match="dim"):
        kse.kse_coefficients(4, 0.1, 1.2, bound_time="kinetic")
    with pytest.raises(ParameterError, match="velocity"):
        kse.kse_coefficients(2, 0.1, 1.2, velocity=velocity.Sonine(2, 0.1),
                             bound_time="kinetic")
    with pytest.raises(ParameterError, match="cm_speed"):
        kse.mean_relative_speed(2, -1.0)
    with pytest.raises(ParameterError, match="density"):
        kse.bound_pair_collision_rate(3, 0.0, 1.0)


# -- conventions: the best estimate by default, the paper's with one switch -------------------
def test_default_is_the_best_estimate_and_paper_switch_sets_every_choice():
    best = kse.kse_coefficients(3, 0.4, 1.1)
    assert best.choices == {"convention": "best", "measure": "flux", "bound_time": "kinetic",
                            "dimer": "exact", "c_eps": 1.0}
    paper = kse.kse_coefficients(3, 0.4, 1.1, convention="paper")
    assert paper.choices == {"convention": "paper", "measure": "paper",
                             "bound_time": "paper", "dimer": "paper", "c_eps": 0.5}
    # the switch is exactly the four explicit choices, and each explicit one overrides
    assert paper.B == kse.kse_coefficients(3, 0.4, 1.1, measure="paper", bound_time="paper",
                                           dimer="paper", c_eps=0.5).B
    mixed = kse.kse_coefficients(3, 0.4, 1.1, measure="paper", convention="best")
    assert mixed.choices["measure"] == "paper" and mixed.choices["bound_time"] == "kinetic"
    # the flux default has the exact capture law at r_crit = sigma: 1 - exp(-E_loss/T)
    for D in (2, 3):
        assert kse.bound_probability(D, 0.7, 1.0) == pytest.approx(1 - math.exp(-0.7), rel=1e-9)
        assert kse.leading_coefficient(D, 0.7, 1.0) == pytest.approx(
            (D - 1) / 2 + (1 - math.exp(-0.7)) / 2, rel=1e-9)
    assert kse.h_per_collision(3, 0.4, 1.1, 0.01) == pytest.approx(
        -best.A * math.log(0.01) + best.B, rel=1e-14)


def test_dimer_choice_shifts_b_by_the_log_of_the_cross_section_ratio():
    for D in (2, 3):
        ex = kse.kse_coefficients(D, 0.5, 1.2, bound_time="log-mean", dimer="exact")
        pa = kse.kse_coefficients(D, 0.5, 1.2, bound_time="log-mean", dimer="paper")
        shift = -ex.P_bound / 2 * math.log(pair.dimer_cross_section_ratio(D) / 1.25 ** (D - 1))
        assert ex.B - pa.B == pytest.approx(shift, rel=1e-10)
        assert abs(shift) > 1e-3  # the two differ visibly (paper-notes 10)


def test_convention_errors_and_a_alone_in_any_dimension():
    with pytest.raises(ParameterError, match="convention"):
        kse.kse_coefficients(2, 0.1, 1.2, convention="latest")
    with pytest.raises(ParameterError, match="dimer"):
        kse.kse_coefficients(2, 0.1, 1.2, dimer="5/4")
    with pytest.raises(ParameterError, match="dim"):  # the exact dimer needs D = 2, 3
        kse.kse_coefficients(4, 0.1, 1.2)
    r = kse.kse_coefficients(4, 0.1, 1.2, include_b=False)
    assert r.B is None and r.A == pytest.approx(kse.leading_coefficient(4, 0.1, 1.2), 1e-15)
    assert kse.kse_coefficients(4, 0.1, 1.2, convention="paper").B is not None
