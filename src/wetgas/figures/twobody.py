"""Figures of the two-body physics: force laws, effective potentials, relative motion."""

from __future__ import annotations

import numpy as np

from wetgas.figures.base import bottom_legend, key, line, plt, provenance, style
from wetgas.models.bridge import extended, minimal
from wetgas.models.critical import b_crit, v_crit


def force_laws(r_crit: float = 1.5):
    """Fig. 1: radial bridge force versus centre distance, at equal E_loss and r_crit.

    Forces in units of E_loss / sigma: Minimal (constant), Extended (linear) and a
    Willett-type law (the paper's Eq. 2) cut at the same rupture distance.  The approach
    branch (no force before contact) is drawn at zero: the hysteresis loop.
    """
    from wetgas.models.bridge import from_force_law
    from wetgas.models.forcelaw import WILLETT_A1, WILLETT_A2, willett_force

    # Willett law with the natural length sqrt(V/sigma) chosen so that s_crit = V^(1/3)
    # equals r_crit - 1 (sigma = 1): V = s_crit^3.  Every law is scaled to do the work
    # E_loss over the bridge, so the surface tension's value drops out.
    s_crit = r_crit - 1.0
    volume = s_crit**3
    angle = 0.0
    willett = from_force_law(
        lambda s: willett_force(s, surface_tension=1.0, contact_angle=angle, volume=volume,
                                diameter=1.0), r_crit)
    r = np.linspace(1.0, r_crit, 400)
    with style():
        fig, ax = plt.subplots(figsize=(3.4, 2.9))
        for c, (model, label) in enumerate(((extended(r_crit), "Extended"),
                                            (minimal(r_crit), "Minimal"),
                                            (willett, "Willett, Eq. (2): "
                                             rf"$V={volume:.3g}\sigma^3$, "
                                             rf"$\theta={angle:g}$"))):
            f = model.force_reduced(r)
            ax.plot(np.r_[r, r_crit], -np.r_[f, 0.0], **line("theory", color=f"C{c}",
                                                             label=label))
        ax.plot([0.85, r_crit + 0.35], [0, 0], **line("guide", color="0.4", lw=0.8))
        ax.annotate("", xy=(1.02, 0.15), xytext=(1.3, 0.15),
                    arrowprops={"arrowstyle": "->", "color": "0.4"})
        ax.text(1.16, 0.3, "approach: no force", ha="center", fontsize=7, color="0.3")
        ax.set_ylim(top=0.8)
        ax.axvline(1.0, **line("guide"))
        ax.set_xlim(0.9, r_crit + 0.3)
        ax.set_xlabel(r"centre distance $r/\sigma$")
        ax.set_ylabel(r"radial force $F_r\,\sigma/E_{\rm loss}$")
        ax.legend(loc="lower right", fontsize=6.8)
        ax.set_title(rf"bridge forces after contact, $r_{{\rm crit}}={r_crit:g}\sigma$")
        provenance(fig, "two-body force laws, no simulation", f"r_crit = {r_crit:g} sigma, "
                   "every law scaled to do the work E_loss between contact and rupture",
                   "Willett: F = pi gamma sigma cos(theta) / (1 + a1 s' + a2 s'^2), "
                   f"s' = s sqrt(sigma/V), a1 = {WILLETT_A1:g}, a2 = {WILLETT_A2:g}, "
                   f"theta = {angle:g}, V = (r_crit - sigma)^3 = {volume:.4g} sigma^3 (rupture "
                   "at s_crit = V^(1/3)); gamma drops out of the scaled force")
    return fig


def effective_potential(r_crit: float = 2.0, w: float = 1.12):
    """Fig. 2: effective potentials of the Extended and the Minimal model at one speed for
    three impact parameters (critical, bound above it, scattering below); right: the
    critical-velocity plane v_crit(b) of both models (the paper's r_crit = 2 sigma).

    The paper draws the v_crit(b) plane as an inset; a panel of its own keeps its axis
    labels clear of the main axes, and every y range follows its curves."""
    r = np.linspace(1.0, r_crit + 1.0, 800)
    energy = w * w - 1.0
    cases = (("scatters", -0.12), ("critical", 0.0), ("bound", 0.12))
    with style():
        fig, axes = plt.subplots(1, 3, figsize=(8.4, 3.2),
                                 gridspec_kw={"width_ratios": (1, 1, 0.72)})
        lo, hi = energy, energy
        for ax, model, name in ((axes[0], extended(r_crit), "(a) Extended"),
                                (axes[1], minimal(r_crit), "(b) Minimal")):
            bc = float(b_crit(model, w))
            g = model.depth(np.minimum(r, r_crit))
            for c, (_, db) in enumerate(cases):
                b = min(bc + db, 1.0)
                phi = w * w * b * b / r**2 - np.where(r < r_crit, g, 0.0)
                lo, hi = min(lo, phi.min()), max(hi, phi.max())
                ax.plot(r, phi, **line("theory", color=f"C{c}", label=rf"$b={b:.2f}\sigma$"))
            ax.axhline(energy, **line("guide", color="0.3", lw=0.8))
            ax.text(2.95, energy + 0.015, r"$m v_i^2/4-E_{\rm loss}$", fontsize=7, ha="right",
                    va="bottom")
            ax.axvline(1.0, **line("guide"))
            ax.set_xlabel(r"$r/\sigma$")
            ax.legend(loc="lower right", fontsize=6.5, handlelength=1.5)
            ax.set_title(rf"{name}, $b_{{\rm crit}}={bc:.2f}\sigma$", fontsize=8.5)
        pad = 0.06 * (hi - lo)
        for ax in axes[:2]:
            ax.set_ylim(lo - pad, hi + pad)
        axes[1].sharey(axes[0])
        axes[1].tick_params(labelleft=False)
        axes[0].set_ylabel(r"$\phi_{\rm eff}(r)/E_{\rm loss}$")
        ins = axes[2]
        bb = np.linspace(0.0, 0.999, 300)
        vmax = w
        for c, (mod, label) in enumerate(((extended(r_crit), "Extended"),
                                          (minimal(r_crit), "Minimal"))):
            v = v_crit(mod, bb)
            vmax = max(vmax, float(np.max(v)))
            ins.plot(bb, v, **line("theory", color=f"C{c + 3}", label=label))
        ins.fill_between(bb, 0, v_crit(extended(r_crit), bb), color="0.88", lw=0)
        ins.axhline(w, **line("guide", color="0.3", lw=0.8))
        span = vmax - 1.0
        ins.text(0.03, w + 0.05 * span, rf"$v_i={w:g}v_{{\rm loss}}$", fontsize=7,
                 va="bottom")
        ins.text(0.35, 1.0 - 0.5 * span, "bound", fontsize=7, ha="center")
        ins.text(0.97, vmax + 0.45 * span, "scattered", fontsize=7, ha="right")
        ins.set_xlim(0, 1)
        ins.set_ylim(1.0 - 0.8 * span, vmax + 0.8 * span)
        ins.set_xlabel(r"$b/\sigma$")
        ins.set_ylabel(r"$v_{\rm crit}/v_{\rm loss}$")
        ins.legend(fontsize=6.5, loc="upper left")
        ins.set_title("(c) critical speed", fontsize=8.5)
        bottom_legend(fig, [key("theory", color=f"C{c}") for c in range(3)],
                      [rf"$b=b_{{\rm crit}}{db:+.2f}\sigma$ ({what})" if db else
                       rf"$b=b_{{\rm crit}}$ ({what})" for what, db in cases],
                      ncol=3, title=r"(a), (b): impact parameter ($b\leq\sigma$)",
                      title_fontsize=6.8)
        provenance(fig, "two-body theory, no simulation",
                   f"Extended and Minimal model, r_crit = {r_crit:g} sigma, v_i = {w:g} v_loss "
                   "(E_loss = m v_loss^2/4)",
                   "phi_eff/E_loss = (v_i/v_loss)^2 b^2/r^2 - g(r), g the bridge's depth "
                   "profile (BridgeModel.depth)")
    return fig


def relative_motion(r_crit: float = 1.5):
    """Fig. RelMot: relative motion r(t) = r_1 - r_2 for (a) sticking and (b) scattering,
    integrated directly (Extended model); circles: contact (r = sigma) and rupture."""
    from wetgas.models.integrate import integrate_impact

    model = extended(r_crit)
    cases = (("(a) sticking", 0.8, 0.7), ("(b) scattering", 1.6, 0.55))
    x_start = 2.0  # free flight to the contact point (the paper's frame), sigma
    phi = np.linspace(0, 2 * np.pi, 300)
    with style():
        fig, axes = plt.subplots(1, 2, figsize=(6.4, 3.6))
        for ax, (title, w, b) in zip(axes, cases, strict=True):
            res = integrate_impact(model, b, w, x_start, record=True, max_contacts=14,
                                   t_max=60.0)
            r = res.trajectory.r
            if res.scattered:  # after the rupture: straight line with the final velocity
                ray = res.r_final + np.outer(np.linspace(0.0, 4.0, 50), res.v_final)
                r = np.vstack([r, ray])
            core = ax.fill(np.cos(phi), np.sin(phi), color="0.88", ec="0.2", lw=0.8)[0]
            rupture, = ax.plot(r_crit * np.cos(phi), r_crit * np.sin(phi),
                               **line("guide", color="0.45", lw=0.8))
            path, = ax.plot(r[:, 0], r[:, 1], **line("theory", color="C0", lw=1.0))
            start, = ax.plot(r[0, 0], r[0, 1], **line("theory", color="C1", marker="o",
                                                      ms=4))
            ax.set_aspect("equal")
            ax.set_xlim(-3.2, 3.2)
            ax.set_ylim(-3.2, 3.2)
            ax.set_xlabel(r"$x/\sigma$")
            ax.set_title(f"{title} ({res.outcome})\n"
                         rf"$b={b}\sigma$, $v_i={w}v_{{\rm loss}}$", fontsize=8.5)
        axes[0].set_ylabel(r"$y/\sigma$")
        bottom_legend(fig, [path, start, core, rupture],
                      [r"relative position $\mathbf{r}_1-\mathbf{r}_2$", "start",
                       r"cores in contact, $r<\sigma$ (excluded)",
                       rf"bridge rupture, $r=r_{{\rm crit}}={r_crit:g}\sigma$"], ncol=2)
        provenance(fig, "two-body equations of motion integrated directly "
                   "(models.integrate.integrate_impact), no many-body simulation",
                   f"Extended model, r_crit = {r_crit:g} sigma, elastic hard cores, free flight "
                   f"x_i = {x_start:g} sigma to the contact point",
                   "lengths in sigma, speeds in v_loss (E_loss = m v_loss^2/4)")
    return fig
