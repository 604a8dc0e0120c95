"""Figures of the analytic theory: x_i distribution, A_D, B_2 and h_KS versus density."""

from __future__ import annotations

import numpy as np

from wetgas.figures.base import NU_ENC, line, note, plt, provenance, style, theory_choices

THEORY_ONLY = "analytic theory, no simulation"


def xi_distribution(dim: int = 2):
    """Fig. xDist: density of x_i / l (velocities averaged) against an exponential of the
    same mean, for the paper's Maxwell pairs and for collision-weighted (flux) pairs."""
    from wetgas.theory.pair import exponential_same_mean, free_distance_pdf, free_distance_stats

    y = np.linspace(1e-4, 3.5, 400)
    with style():
        fig, ax = plt.subplots()
        for measure, kind in (("paper", "theory_paper"), ("flux", "theory_flux")):
            mean = free_distance_stats(dim, measure=measure).mean
            ax.plot(y, free_distance_pdf(y, dim, measure=measure),
                    **line(kind, color="C0", label=rf"{measure} measure, "
                                                   rf"$\langle x_i\rangle={mean:.3f}\,l$"))
        ax.plot(y, exponential_same_mean(y, dim, measure="paper"),
                **line("theory_paper", color="C1",
                       label="exponential of the same mean (paper measure)"))
        ax.set_xlabel(r"$x_i/l$")
        ax.set_ylabel(r"$l\,P(x_i)$")
        ax.set_xlim(0, 3.5)
        ax.set_ylim(bottom=0)
        ax.legend(loc="upper right", fontsize=6.8)
        ax.set_title(rf"free distance of colliding pairs, $D={dim}$")
        provenance(fig, THEORY_ONLY, f"D = {dim}, dry pairs, velocities averaged",
                   "paper measure: Maxwell-distributed pairs (the paper's Eq. (average)); "
                   "flux measure: pairs weighted by their relative speed, as collisions are",
                   "l: the mean free path")
    return fig


def delta_a(r_crit: float = 1.0):
    """Fig. LeadingT: Delta A_D = P_bound / 2 versus E_loss/T, D = 2 and 3 (colour),
    Minimal model at r_crit = sigma (the paper's choice), both measures (line style)."""
    from wetgas.theory.kse import leading_coefficient

    eps = np.linspace(0.0, 2.0, 201)
    with style():
        fig, ax = plt.subplots()
        for dim in (2, 3):
            a = leading_coefficient(dim, eps, r_crit, model="minimal", measure="paper")
            ax.plot(eps, a - (dim - 1) / 2, **line("theory_paper", color=f"C{dim - 2}",
                                                   label=f"D = {dim}, paper measure"))
        flux = {dim: leading_coefficient(dim, eps, r_crit, model="minimal", measure="flux")
                - (dim - 1) / 2 for dim in (2, 3)}
        if np.allclose(flux[2], flux[3], rtol=1e-9, atol=1e-12):
            # at r_crit = sigma a flux-weighted pair binds iff v_n < v_loss, and v_n has
            # the same density in every D: the two curves are one (paper-notes 15)
            ax.plot(eps, flux[2], **line("theory_flux", color="C2",
                                         label="D = 2 and 3, flux measure (one curve)"))
            note(ax, "flux: D = 2 and 3 coincide,\n"
                 r"$\Delta A=(1-e^{-E_{\rm loss}/T})/2$ exactly", 0.97, 0.62, ha="right",
                 fontsize=6.5, color="C2")
        else:
            for dim in (2, 3):
                ax.plot(eps, flux[dim], **line("theory_flux", color=f"C{dim - 2}",
                                               label=f"D = {dim}, flux measure"))
        ax.set_xlabel(r"$E_{\rm loss}/T$")
        ax.set_ylabel(r"$\Delta A_D = A_D-(D-1)/2 = P_{\rm bound}/2$", fontsize=8)
        ax.set_xlim(0, 2)
        ax.set_ylim(0, 0.5)
        ax.legend(loc="lower right", fontsize=6.5)
        ax.set_title(rf"leading KSE coefficient, $r_{{\rm crit}}={r_crit:g}\sigma$")
        provenance(fig, THEORY_ONLY, f"Minimal model, r_crit = {r_crit:g} sigma, D = 2 and 3",
                   "theory.kse.leading_coefficient in the paper and the flux measure "
                   "(A_D depends on the measure alone)")
    return fig


def b2_coefficient():
    """Fig. BCoeff: B_2 versus E_loss/T (Minimal model), for r_crit = sigma and 1.07 sigma
    (colour), in the paper's convention and in the best estimate (line style)."""
    from wetgas.theory.kse import kse_coefficients

    eps = np.concatenate([[0.0], np.logspace(-3, np.log10(2.0), 40)])
    kinds = {"paper": ("theory_paper", "paper's convention"),
             "best": ("theory_flux", "best estimate (flux measure)")}
    choices = {}
    with style():
        fig, ax = plt.subplots()
        for c, rc in enumerate((1.0, 1.07)):
            for conv, (kind, name) in kinds.items():
                res = kse_coefficients(2, eps, rc, model="minimal", convention=conv)
                choices[conv] = res.choices
                ax.plot(eps, np.ravel(res.B), **line(kind, color=f"C{c}",
                                                     label=rf"$r_{{\rm crit}}={rc:g}\sigma$, "
                                                           f"{name}"))
        ax.set_xlabel(r"$E_{\rm loss}/T$")
        ax.set_ylabel(r"$B_2$")
        ax.set_xlim(0, 2)
        ax.legend(loc="upper right", fontsize=6.3)
        ax.set_title("density-independent KSE coefficient, D = 2")
        provenance(fig, THEORY_ONLY, "Minimal model, D = 2",
                   *(f"{conv}: {theory_choices(ch)}" for conv, ch in choices.items()))
    return fig


def hks_density(r_crit: float = 1.0, eps_values=(0.0, 0.1, 0.5)):
    """Fig. VasiPlot: 2D KS entropy per encounter h_KS/(N nu_enc) = -A ln(n s^2) + B versus
    the density, for three bridge energies (Minimal model, the paper's convention)."""
    from wetgas.theory.kse import kse_coefficients

    dens = np.logspace(-4, -1, 200)
    with style():
        fig, ax = plt.subplots()
        for c, eps in enumerate(eps_values):
            res = kse_coefficients(2, eps, r_crit, model="minimal", convention="paper")
            label = "dry" if eps == 0 else rf"$E_{{\rm loss}}/T={eps:g}$"
            ax.plot(dens, -float(res.A) * np.log(dens) + float(res.B),
                    **line("theory_paper", color=f"C{c}", label=label))
        ax.set_xscale("log")
        ax.set_xlabel(r"$n\sigma^2$")
        ax.set_ylabel(r"$h_{\rm KS}/(N\nu_{\rm enc})$")
        ax.legend(loc="upper right")
        ax.set_title(rf"KS entropy per encounter, $D=2$, $r_{{\rm crit}}={r_crit:g}\sigma$")
        provenance(fig, THEORY_ONLY, f"Minimal model, D = 2, r_crit = {r_crit:g} sigma",
                   "the paper's convention: " + theory_choices(res.choices), NU_ENC)
    return fig
