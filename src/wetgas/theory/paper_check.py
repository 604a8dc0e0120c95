"""Recompute every number the paper states (``wetgas theory paper-check``).

Each row: ``quantity``, the ``paper``'s value (as printed), the ``computed`` value (by
wetgas, with the method named in the note), whether they ``agree`` (at the precision the
paper states; ``None`` where nothing can be recomputed here) and a ``note``.  The
derivations behind each disagreement are in docs/paper-notes.md.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate

EULER = float(np.euler_gamma)


def _row(quantity, paper, computed, agrees, note):
    return {"quantity": quantity, "paper": paper, "computed": computed,
            "agrees": None if agrees is None else bool(agrees), "note": note}


def _close(paper: float, computed: float, tol: float) -> bool:
    return abs(paper - computed) <= tol


def _paper_discriminant(b, v, gamma):
    """The discriminant printed in the paper's Sec. II (v in v_loss)."""
    return (16 * v**4 * b**4
            + (8 * v**6 - 4 * v**4 * (5 * gamma + 9) + v**2 * (27 + 18 * gamma - gamma**2))
            * b**2
            - v**6 + v**8 + 3 * v**6 * gamma + 3 * v**4 * (gamma - 1) * gamma
            + v**2 * (gamma - 3) * gamma**2 - gamma**3)


def two_body_rows() -> list[dict]:
    """Rows of the two-body numbers: critical velocities and b_crit, restitution."""
    from wetgas.models.bridge import extended, minimal
    from wetgas.models.critical import b_crit, b_crit_extended_paper, v_crit
    from wetgas.models.forcelaw import energy_restitution, restitution

    rows = []
    v0 = [float(v_crit(m(rc), 0.0, method="numeric")) for m in (minimal, extended)
          for rc in (1.07, 2.0)]
    rows.append(_row("v_crit(b=0) / v_loss", 1.0, max(v0), _close(1.0, max(v0), 1e-12),
                     "numeric tangency, Minimal and Extended, r_crit = 1.07, 2"))
    b = np.linspace(0.0, 0.999, 500)
    dev = max(float(np.max(np.abs(v_crit(minimal(rc), b, method="numeric")
                                  / v_crit(minimal(rc), b, method="closed") - 1.0)))
              for rc in (1.01, 1.5, 2.0))
    rows.append(_row("Eq. (MCMkrit) v_crit(b), Minimal model", "1/sqrt(1-b^2/r_c^2)",
                     dev, dev < 1e-10,
                     "max relative deviation from the numeric tangency; exact for all "
                     "b <= sigma <= r_crit (convex effective potential)"))
    w = np.linspace(1.0005, 1.6, 400)
    dev = 0.0
    for rc in (1.2, 1.5, 2.0):
        num = b_crit(extended(rc), w, method="numeric")
        pap = b_crit_extended_paper(w, rc)
        dev = max(dev, float(np.max(np.abs(num - pap))))
    rows.append(_row("Eq. (ECMkrit) b_crit(v), Extended model", "closed form", dev, dev < 1e-9,
                     "max |b_paper - b_numeric| / sigma, r_crit = 1.2, 1.5, 2 sigma"))
    # the printed quartic discriminant, evaluated on the numeric critical line
    bb = np.linspace(0.1, 0.9, 9)
    on_line = {}
    for unit_name in ("sigma", "r_crit - sigma"):
        worst = 0.0
        for rc in (1.2, 1.5, 3.0):
            wc = v_crit(extended(rc), bb)
            gam = (2 * rc - 1) / (rc - 1) ** 2
            scale = 1.0 if unit_name == "sigma" else rc - 1.0
            off = np.abs(_paper_discriminant(bb / scale, 1.2 * wc, gam)).max()
            worst = max(worst, float(np.abs(_paper_discriminant(bb / scale, wc, gam)).max() / off))
        on_line[unit_name] = worst
    rows.append(_row("quartic discriminant vanishes on the critical line", "b in sigma",
                     on_line, on_line["sigma"] < 1e-8,
                     "max |disc| on the line / max off it (r_crit = 1.2, 1.5, 3): it vanishes "
                     "only with b in units of r_crit - sigma (coincides at r_crit = 2 sigma)"))
    wv = 2.0
    rows.append(_row("restitution eps = E_f/E_i (text) vs Eq. (ResKoeff)",
                     "sqrt(1 - E_loss/E_i)",
                     {"E_f/E_i": float(energy_restitution(wv)),
                      "v_f/v_i": float(restitution(wv))}, False,
                     "at v_i = 2 v_loss: Eq. (ResKoeff) is the velocity ratio, the text's "
                     "E_f/E_i its square (paper-notes 3)"))
    return rows


def pair_rows() -> list[dict]:
    """Rows of the pair ensemble: mean free paths, free distances, the dimer."""
    from wetgas.theory.pair import (
        dimer_cross_section_ratio,
        dimer_speed_factor,
        free_distance_pdf,
        free_distance_stats,
        mean_free_path,
    )

    rows = []
    s2 = free_distance_stats(2, measure="paper")
    rows.append(_row("<x_i>/l, D = 2", 0.71, s2.mean, _close(0.71, s2.mean, 0.005),
                     "paper measure (Maxwell pairs), quadrature; flux measure: "
                     f"{free_distance_stats(2, measure='flux').mean:.4f}"))
    rows.append(_row("<ln x_i/l>, D = 2", -1.01, s2.mean_log, _close(-1.01, s2.mean_log, 0.01),
                     "paper measure; -1.0160 is truncated, not rounded, to -1.01 (the "
                     "paper's B_2 = -0.52(8) uses -1.016); flux measure: "
                     f"{free_distance_stats(2, measure='flux').mean_log:.4f}"))
    euler = integrate.quad(lambda y: math.exp(-y) * math.log(y), 0, np.inf)[0]
    rows.append(_row("<ln x/l> for x exponential with mean l", -0.5772, euler,
                     _close(-0.5772, euler, 5e-5), "quadrature: -gamma_Euler, any D"))
    p0 = float(free_distance_pdf(1e-9, 2)) * s2.mean
    rows.append(_row("P(x_i) falls faster than an exponential at small x_i", "yes",
                     p0, p0 > 1.0, "l P(0) <x_i>/l > 1: more short free paths than an "
                     "exponential of the same mean"))
    for dim, formula in ((2, 1 / (2 * math.sqrt(2))), (3, 1 / (math.sqrt(2) * math.pi))):
        # independent: l = <|v|> / nu, nu = n S_D <|g|>, <|g|> = sqrt(2) <|v|>
        area = math.pi ** ((dim - 1) / 2) / math.gamma((dim + 1) / 2)
        kinetic = 1.0 / (area * math.sqrt(2.0))
        rows.append(_row(f"mean free path l n sigma^(D-1), D = {dim}", formula,
                         float(mean_free_path(1.0, dim)),
                         _close(formula, float(mean_free_path(1.0, dim)), 1e-12)
                         and _close(formula, kinetic, 1e-12),
                         "Gamma((D+1)/2)/(sqrt2 pi^((D-1)/2)) = 1/(sqrt2 n S_D), S_D the "
                         "collision cross-section"))
    for dim in (2, 3):
        ratio = float(dimer_cross_section_ratio(dim))
        paper = 1.25 ** (dim - 1)
        rows.append(_row(f"l' cross-section factor (5/4)^(D-1), D = {dim}", paper, ratio,
                         _close(paper, ratio, 0.005),
                         "orientation-averaged cross-section of a touching dimer / sphere "
                         "(quadrature); the paper's 5/4 sigma is a rough mean (paper-notes)"))
    speed = float(dimer_speed_factor(3))
    rows.append(_row("l' mass-ratio factor", math.sqrt(2 / 3), speed,
                     _close(math.sqrt(2 / 3), speed, 1e-12),
                     "<|V|>/<|v|> over <|V-v3|>/<|v-v3|>, Maxwell (any D)"))
    return rows


def kse_rows() -> list[dict]:
    """Rows of the KS-entropy coefficients A_D, B_D and their constants."""
    from wetgas.theory.asymptotics import a2_small_eps
    from wetgas.theory.kse import (
        a2_closed_form,
        c_constant,
        c_tilde_constant,
        dry_b_coefficient_2d,
        kse_coefficients,
        leading_coefficient,
    )
    from wetgas.theory.pair import bound_pair_mean_free_path

    rows = []
    for dim in (2, 3):
        # independent: (D-1) ln(l/sigma) - (D-2) <ln b> at n sigma^D = 1, <ln b> by quadrature
        lnb = integrate.quad(lambda b, d=dim: (d - 1) * b ** (d - 2) * math.log(b), 0, 1)[0]
        l1 = math.gamma((dim + 1) / 2) / (math.sqrt(2) * math.pi ** ((dim - 1) / 2))
        direct = -((dim - 1) * math.log(l1) - (dim - 2) * lnb)
        rows.append(_row(f"C_D, D = {dim}", "formula", c_constant(dim),
                         _close(direct, c_constant(dim), 1e-12),
                         f"direct from l and <ln b>: {direct:.10f}"))
        ct = -math.log(float(bound_pair_mean_free_path(1.0, dim)))
        rows.append(_row(f"C~_D, D = {dim}", "formula", c_tilde_constant(dim),
                         _close(ct, c_tilde_constant(dim), 1e-12), "= -ln(n l'), direct"))
    rows.append(_row("Eq. (LT1): coefficient of ln n sigma^D from the first two terms",
                     "-1", "-(D-1)", False,
                     "typo for D != 2: (D-1) ln(l/sigma) carries -(D-1) ln n sigma^D; A_D "
                     "needs it (paper-notes 2)"))
    for dim in (2, 3):
        a0 = float(leading_coefficient(dim, 0.0, 1.5, convention="paper"))
        rows.append(_row(f"dry limit A_D, D = {dim}", (dim - 1) / 2, a0,
                         _close((dim - 1) / 2, a0, 1e-14), "E_loss = 0, any r_crit"))
    eps_grid = np.array([0.05, 0.3, 1.0, 3.0])
    dev = float(np.max(np.abs(a2_closed_form(eps_grid, 1.2)
                              - leading_coefficient(2, eps_grid, 1.2, convention="paper"))))
    rows.append(_row("A_2 = 1 - (1/2) int exp(-eps f(x, gamma)) dx", "closed form", dev,
                     dev < 1e-10, "D = 2 form against the general-D code, r_crit = 1.2"))
    # small-eps expansion: extrapolate the exact A_2 numerically
    def exact_a2(e):
        # the integrand drops from 1 to 0 within ~eps of x = 1: split there
        cuts = [0.0, 1.0 - 1e3 * e, 1.0 - 10 * e, 1.0 - e / 10, 1.0]
        return 1.0 - 0.5 * sum(
            integrate.quad(lambda x: math.exp(-e / ((1 - x) * (1 + x))), lo, hi,
                           epsabs=1e-17, epsrel=1e-13, limit=200)[0]
            for lo, hi in zip(cuts[:-1], cuts[1:], strict=True))

    e1, e2 = 1e-5, 1e-6
    d1 = (exact_a2(e1) - 0.5) / e1
    d2 = (exact_a2(e2) - 0.5) / e2
    slope = (d1 - d2) / math.log(e1 / e2)
    rows.append(_row("small eps: coefficient of eps ln eps in A_2", -0.25, slope,
                     _close(-0.25, slope, 1e-3), "finite differences of exact quadrature "
                     "at eps = 1e-5, 1e-6"))
    c_num = d2 + 0.25 * math.log(e2)
    c_paper = float(a2_small_eps(1.0, constant="paper") - 0.5)
    rows.append(_row("small eps: constant C in A_2 = 1/2 + eps(C - ln(eps)/4)", 0.56, c_num,
                     _close(0.56, c_num, 0.005),
                     f"exact quadrature at eps = 1e-6; derived (1 - gamma_E + 2 ln 2)/4 = "
                     f"{(1 - EULER + 2 * math.log(2)) / 4:.6f}; the paper's own expression "
                     f"evaluates to {c_paper:.5f} (paper-notes 1)"))
    last = integrate.quad(lambda b: math.log(2 / math.sqrt(1 - b * b)), 0, 1)[0]
    rows.append(_row("dry limit of <ln sigma|dtheta_scatt/db|>_scatt", 1.0, last,
                     _close(1.0, last, 1e-12), "quadrature of ln(2/sqrt(1-b^2))"))
    from wetgas.theory import kse  # the exact dry rows need the ACCURATE B_D quadrature

    term = float(kse_coefficients(2, 0.0, 1.0, quadrature=kse.ACCURATE, convention="paper")
                 .terms["log_dtheta_db_scatt"])
    rows.append(_row("same, from the scattering-angle code at E_loss = 0", 1.0, term,
                     _close(1.0, term, 1e-8), "orbits.dtheta_db averaged by the KSE code"))
    b2 = dry_b_coefficient_2d("paper")
    rows.append(_row("B_2, dry limit, this method", "-0.52(8)", b2, _close(-0.528, b2, 0.0015),
                     "paper measure; flux measure: "
                     f"{dry_b_coefficient_2d('flux'):.5f}"))
    b2_full = float(kse_coefficients(2, 0.0, 1.0, quadrature=kse.ACCURATE,
                                     convention="paper").B)
    rows.append(_row("B_2, dry limit, full B_D code at eps = 0", "-0.52(8)", b2_full,
                     _close(b2, b2_full, 1e-8), "agrees with the closed dry expression"))
    rows.append(_row("B_2 of dry disks: analytic estimate / simulation (van Beijeren et al.)",
                     "0.1045 / 0.679", None, None,
                     "literature values; needs tangent-space dynamics (not recomputed here)"))
    p = 0.3
    series = sum((k + 1) * p**k for k in range(400))
    rows.append(_row("alpha = 1 + 2P + 3P^2 + ... = 1/(1-P)^2", 1 / (1 - p) ** 2, series,
                     _close(1 / (1 - p) ** 2, series, 1e-12), "series summed at P = 0.3"))
    return rows


def orbit_rows() -> list[dict]:
    """Rows of the orbits: scattering angles and their divergence at the critical b."""
    from wetgas.models.bridge import extended, minimal
    from wetgas.models.orbits import critical_divergence, dtheta_db, scattering_angle

    rows = []
    _, _, kt_ext, kp_ext = critical_divergence(extended(1.5), np.array([0.5]))
    _, _, kt_min, kp_min = critical_divergence(minimal(1.5), np.array([0.5]))
    rows.append(_row("phi_arc, t_arc diverge at the critical line (Extended), finite (Minimal)",
                     "yes", {"extended_kappa_t": float(kt_ext[0]),
                             "minimal_kappa_t": float(kt_min[0])},
                     kt_ext[0] > 0 and kt_min[0] == 0,
                     "coefficient of ln(1/distance) at b = 0.5, r_crit = 1.5 (logarithmic)"))
    b, w = 0.5, 3.0
    model = extended(1.5)
    th = float(scattering_angle(model, b, w))
    thb = float(dtheta_db(model, b, w))
    xcol = math.sqrt(1 - b * b)
    rows.append(_row("x_col dtheta/db ~ -2 (used in Eq. DetM_)", -2.0, xcol * thb,
                     None, "Extended, r_crit = 1.5, b = 0.5, v = 3 v_loss; exact only dry"))
    rows.append(_row("cos theta ~ 2 b^2 - 1 (used in Eq. DetM_)", 2 * b * b - 1, math.cos(th),
                     None, "same orbit; exact only dry"))
    return rows


def misc_rows() -> list[dict]:
    """Rows of what remains: the volume fraction and the bond-number claim."""
    phi = math.pi / 6 * 0.074
    return [_row("volume fraction of n sigma^3 = 0.074", 0.039, phi, _close(0.039, phi, 5e-4),
                 "phi = pi n sigma^3 / 6"),
            _row("P(2 bridges) suppressed by > 3 orders of magnitude (bond-number figure)",
                 "> 1e3", None, None,
                 "a simulation claim, relative to an unnamed quantity: `wetgas reproduce` "
                 "measures it (data/bond_numbers.json); at r_crit = 1.07 sigma, T = 10 "
                 "E_loss, P(1)/P(2) = 31 and P(0)/P(2) = 370 (paper-notes 21)")]


def paper_check() -> list[dict]:
    """All rows of the paper check (a list of dicts, JSON-ready)."""
    return two_body_rows() + pair_rows() + kse_rows() + orbit_rows() + misc_rows()
