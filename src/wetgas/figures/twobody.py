"""Figures of the two-body physics: force laws, effective potentials, relative motion."""

from __future__ import annotations

import numpy as np

from wetgas.figures.base import plt, style
from wetgas.models.bridge import extended, minimal
from wetgas.models.critical import b_crit, v_crit


def force_laws(r_crit: float = 1.5):
    """Fig. 1: radial bridge force versus centre distance, at equal E_loss and r_crit.

    Forces in units of E_loss / sigma: Minimal (constant), Extended (linear) and a
    Willett-type law (the paper's Eq. 2) cut at the same rupture distance.  The approach
    branch (no force before contact) is drawn at zero: the hysteresis loop.
    """
    from wetgas.models.bridge import from_force_law
    from wetgas.models.forcelaw import willett_force

    # Willett law with the natural length sqrt(V/sigma) chosen so that s_crit = V^(1/3)
    # equals r_crit - 1 (sigma = 1): V = s_crit^3.
    s_crit = r_crit - 1.0
    volume = s_crit**3
    willett = from_force_law(
        lambda s: willett_force(s, surface_tension=1.0, contact_angle=0.0, volume=volume,
                                diameter=1.0), r_crit)
    r = np.linspace(1.0, r_crit, 400)
    with style():
        fig, ax = plt.subplots()
        for model, label, ls in ((extended(r_crit), "Extended", "-"),
                                 (minimal(r_crit), "Minimal", ":"),
                                 (willett, "Willett, Eq. (2)", "--")):
            f = model.force_reduced(r)
            ax.plot(np.r_[r, r_crit], -np.r_[f, 0.0], ls=ls, label=label)
        ax.plot([0.85, r_crit + 0.35], [0, 0], color="0.4", lw=0.8)
        ax.annotate("", xy=(1.02, 0.15), xytext=(1.3, 0.15),
                    arrowprops={"arrowstyle": "->", "color": "0.4"})
        ax.text(1.16, 0.3, "approach: no force", ha="center", fontsize=7, color="0.3")
        ax.set_ylim(top=0.8)
        ax.axvline(1.0, color="0.6", lw=0.6)
        ax.set_xlim(0.9, r_crit + 0.3)
        ax.set_xlabel(r"centre distance $r/\sigma$")
        ax.set_ylabel(r"radial force $F_r\,\sigma/E_{\rm loss}$")
        ax.legend(loc="lower right")
        ax.set_title(rf"bridge forces after contact, $r_{{\rm crit}}={r_crit:g}\sigma$")
    return fig


def effective_potential(r_crit: float = 2.0, w: float = 1.12):
    """Fig. 2: effective potentials of the Extended and the Minimal model at one speed for
    three impact parameters (critical, bound above it, scattering below); right: the
    critical-velocity plane v_crit(b) of both models (the paper's r_crit = 2 sigma).

    The paper draws the v_crit(b) plane as an inset; a panel of its own keeps its axis
    labels clear of the main axes, and the potentials' y-range follows the curves."""
    r = np.linspace(1.0, r_crit + 1.0, 800)
    energy = w * w - 1.0
    with style():
        fig, axes = plt.subplots(1, 3, figsize=(8.4, 3.0),
                                 gridspec_kw={"width_ratios": (1, 1, 0.72)})
        lo, hi = energy, energy
        for ax, model, name in ((axes[0], extended(r_crit), "Extended"),
                                (axes[1], minimal(r_crit), "Minimal")):
            bc = float(b_crit(model, w))
            g = model.depth(np.minimum(r, r_crit))
            for b, ls, label in ((bc - 0.12, (0, (1, 2)), "scatters"),
                                 (bc, "-", r"critical"),
                                 (min(bc + 0.12, 1.0), (0, (1, 0.7)), "bound")):
                phi = w * w * b * b / r**2 - np.where(r < r_crit, g, 0.0)
                lo, hi = min(lo, phi.min()), max(hi, phi.max())
                ax.plot(r, phi, ls=ls, label=rf"{label}, $b={b:.2f}\sigma$")
            ax.axhline(energy, color="0.3", lw=0.8, ls="--")
            ax.text(2.95, energy + 0.03, r"$m v_i^2/4-E_{\rm loss}$", fontsize=7, ha="right",
                    va="bottom")
            ax.axvline(1.0, color="0.6", lw=0.6)
            ax.set_xlabel(r"$r/\sigma$")
            ax.legend(loc="lower right", fontsize=6.5)
            ax.set_title(rf"{name}, $r_{{\rm crit}}={r_crit:g}\sigma$, "
                         rf"$v_i={w:g}v_{{\rm loss}}$", fontsize=8.5)
        pad = 0.12 * (hi - lo)
        for ax in axes[:2]:  # room below the curves for the legend
            ax.set_ylim(lo - 2.2 * pad - 0.35 * (hi - lo), hi + pad)
        axes[1].sharey(axes[0])
        axes[1].tick_params(labelleft=False)
        axes[0].set_ylabel(r"$\phi_{\rm eff}(r)/E_{\rm loss}$")
        ins = axes[2]
        bb = np.linspace(0.0, 0.999, 300)
        for mod, label in ((extended(r_crit), "Extended"), (minimal(r_crit), "Minimal")):
            ins.plot(bb, v_crit(mod, bb), label=label, lw=1.0)
        ins.fill_between(bb, 0, v_crit(extended(r_crit), bb), color="0.85")
        ins.axhline(w, color="0.3", lw=0.8, ls="--")
        ins.text(0.03, w + 0.03, rf"$v_i={w:g}v_{{\rm loss}}$", fontsize=7, va="bottom")
        ins.text(0.35, 0.5, "bound", fontsize=7, ha="center")
        ins.text(0.5, 1.4, "scattered", fontsize=7, ha="center")
        ins.set_xlim(0, 1)
        ins.set_ylim(0, 1.6)
        ins.set_xlabel(r"$b/\sigma$")
        ins.set_ylabel(r"$v_{\rm crit}/v_{\rm loss}$")
        ins.legend(fontsize=6.5, loc="lower right")
        ins.set_title("critical speed", fontsize=8.5)
    return fig


def relative_motion(r_crit: float = 1.5):
    """Fig. RelMot: relative motion r(t) = r_1 - r_2 for (a) sticking and (b) scattering,
    integrated directly (Extended model); circles: contact (r = sigma) and rupture."""
    from wetgas.models.integrate import integrate_impact

    model = extended(r_crit)
    cases = (("(a) sticking", 0.8, 0.7), ("(b) scattering", 1.6, 0.55))
    phi = np.linspace(0, 2 * np.pi, 300)
    with style():
        fig, axes = plt.subplots(1, 2, figsize=(6.4, 3.5))
        for ax, (title, w, b) in zip(axes, cases, strict=True):
            res = integrate_impact(model, b, w, 2.0, record=True, max_contacts=14,
                                   t_max=60.0)
            r = res.trajectory.r
            if res.scattered:  # after the rupture: straight line with the final velocity
                ray = res.r_final + np.outer(np.linspace(0.0, 4.0, 50), res.v_final)
                r = np.vstack([r, ray])
            ax.plot(np.cos(phi), np.sin(phi), color="0.2", lw=0.8)
            core = ax.fill(np.cos(phi), np.sin(phi), color="0.85", ec="0.2", lw=0.8)[0]
            rupture, = ax.plot(r_crit * np.cos(phi), r_crit * np.sin(phi), color="0.5",
                               lw=0.6, ls="--")
            path, = ax.plot(r[:, 0], r[:, 1], lw=1.0)
            start, = ax.plot(r[0, 0], r[0, 1], "o", ms=3)
            ax.set_aspect("equal")
            ax.set_xlim(-3.2, 3.2)
            ax.set_ylim(-3.2, 3.2)
            ax.set_xlabel(r"$x/\sigma$")
            ax.set_title(f"{title} ({res.outcome})\n"
                         rf"$b={b}\sigma$, $v_i={w}v_{{\rm loss}}$", fontsize=8.5)
        axes[0].set_ylabel(r"$y/\sigma$")
        fig.legend([path, start, core, rupture],
                   [r"relative position $\mathbf{r}_1-\mathbf{r}_2$", "start",
                    r"cores in contact, $r<\sigma$ (excluded)",
                    rf"bridge rupture, $r=r_{{\rm crit}}={r_crit:g}\sigma$"],
                   loc="outside lower center", ncol=2, fontsize=7, frameon=False)
    return fig
