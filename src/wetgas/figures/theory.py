"""Figures of the analytic theory: x_i distribution, A_D, B_2 and h_KS versus density."""

from __future__ import annotations

import numpy as np

from wetgas.figures.base import plt, style


def xi_distribution(dim: int = 2):
    """Fig. xDist: density of x_i / l (velocities averaged) against an exponential of the
    same mean, for the paper's Maxwell pairs and for collision-weighted (flux) pairs."""
    from wetgas.theory.pair import exponential_same_mean, free_distance_pdf, free_distance_stats

    y = np.linspace(1e-4, 3.5, 400)
    with style():
        fig, ax = plt.subplots()
        for measure, ls in (("paper", "-"), ("flux", "-.")):
            mean = free_distance_stats(dim, measure=measure).mean
            ax.plot(y, free_distance_pdf(y, dim, measure=measure), ls=ls,
                    label=rf"$P(x_i)$, {measure} measure, $\langle x_i\rangle={mean:.3f}\,l$")
        ax.plot(y, exponential_same_mean(y, dim, measure="paper"), "--", color="0.35",
                label="exponential, same mean (paper)")
        ax.set_xlabel(r"$x_i/l$")
        ax.set_ylabel(r"$l\,P(x_i)$")
        ax.set_xlim(0, 3.5)
        ax.set_ylim(bottom=0)
        ax.legend(loc="upper right")
        ax.set_title(rf"free distance of colliding pairs, $D={dim}$")
    return fig


def delta_a(r_crit: float = 1.0):
    """Fig. LeadingT: Delta A_D = P_bound / 2 versus E_loss/T, D = 2 (solid) and 3 (dashed),
    Minimal model at r_crit = sigma (the paper's choice), both measures."""
    from wetgas.theory.kse import leading_coefficient

    eps = np.linspace(0.0, 2.0, 201)
    with style():
        fig, ax = plt.subplots()
        for dim, ls in ((2, "-"), (3, "--")):
            a = leading_coefficient(dim, eps, r_crit, model="minimal", measure="paper")
            ax.plot(eps, a - (dim - 1) / 2, ls=ls, lw=1.4, color=f"C{dim - 2}",
                    label=f"D={dim}, paper measure")
        flux = {dim: leading_coefficient(dim, eps, r_crit, model="minimal", measure="flux")
                - (dim - 1) / 2 for dim in (2, 3)}
        ax.plot(eps, flux[2], "-", lw=0.9, color="C2", label="D=2, flux measure")
        ax.plot(eps[::12], flux[3][::12], "x", ms=4, color="C2", label="D=3, flux measure")
        if r_crit == 1.0 and np.allclose(flux[2], flux[3], rtol=1e-9, atol=1e-12):
            # at r_crit = sigma a flux-weighted pair binds iff v_n < v_loss, and v_n has
            # the same density in every D: the two curves are one (paper-notes 15)
            ax.text(0.97, 0.6, "flux: D = 2 and 3 coincide,\n"
                    r"$\Delta A=(1-e^{-E_{\rm loss}/T})/2$ exactly", transform=ax.transAxes,
                    ha="right", va="top", fontsize=6.5, color="C2")
        ax.set_xlabel(r"$E_{\rm loss}/T$")
        ax.set_ylabel(r"$\Delta A_D = P_{\rm bound}/2$")
        ax.set_xlim(0, 2)
        ax.set_ylim(0, 0.5)
        ax.legend(loc="lower right", fontsize=6.5)
        ax.set_title(rf"leading KSE coefficient, $r_{{\rm crit}}={r_crit:g}\sigma$")
    return fig


def b2_coefficient():
    """Fig. BCoeff: B_2 versus E_loss/T (Minimal model), for r_crit = sigma and 1.07 sigma,
    in the paper's convention and in the best estimate (kse's default)."""
    from wetgas.theory.kse import kse_coefficients

    eps = np.concatenate([[0.0], np.logspace(-3, np.log10(2.0), 40)])
    names = {"paper": "paper", "best": "best (flux, kinetic $t_3$, exact dimer)"}
    with style():
        fig, ax = plt.subplots()
        for rc, ls in ((1.0, "-"), (1.07, "--")):
            for conv, lw, color in (("paper", 1.4, "C0"), ("best", 1.0, "C1")):
                b2 = np.ravel(kse_coefficients(2, eps, rc, model="minimal",
                                               convention=conv).B)
                ax.plot(eps, b2, ls=ls, lw=lw, color=color,
                        label=rf"$r_{{\rm crit}}={rc:g}\sigma$, {names[conv]}")
        ax.set_xlabel(r"$E_{\rm loss}/T$")
        ax.set_ylabel(r"$B_2$")
        ax.set_xlim(0, 2)
        ax.legend(loc="upper right", fontsize=6)
        ax.set_title("density-independent KSE coefficient, D = 2")
    return fig


def hks_density(r_crit: float = 1.0, eps_values=(0.0, 0.1, 0.5)):
    """Fig. VasiPlot: 2D KS entropy per collision h_KS/(N nu) = -A ln(n s^2) + B versus the
    density, for three bridge energies (Minimal model, the paper's convention)."""
    from wetgas.theory.kse import kse_coefficients

    dens = np.logspace(-4, -1, 200)
    with style():
        fig, ax = plt.subplots()
        for eps, ls in zip(eps_values, ("-", "--", "-."), strict=False):
            res = kse_coefficients(2, eps, r_crit, model="minimal", convention="paper")
            label = "dry" if eps == 0 else rf"$E_{{\rm loss}}/T={eps:g}$"
            ax.plot(dens, -float(res.A) * np.log(dens) + float(res.B), ls=ls, label=label)
        ax.set_xscale("log")
        ax.set_xlabel(r"$n\sigma^2$")
        ax.set_ylabel(r"$h_{\rm KS}/(N\nu)$")
        ax.legend(loc="upper right")
        ax.set_title(rf"KS entropy, $D=2$, $r_{{\rm crit}}={r_crit:g}\sigma$")
    return fig
