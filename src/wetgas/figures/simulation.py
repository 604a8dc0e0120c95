"""Figures of simulation results: they draw stored experiment results, nothing more."""

from __future__ import annotations

import math

import numpy as np

from wetgas.figures.base import plt, style


def _pm(x: float, err: float) -> str:
    """``x \\pm err`` in fixed decimals, to the first digit of the error."""
    d = max(0, math.ceil(-math.log10(err))) if err > 0 else 3
    return rf"{x:.{d}f}\pm{err:.{d}f}"


def bond_numbers(result: dict):
    """The paper's bond-number figure: P(k) at n sigma^3 = 0.074 for several T/E_loss,
    with P(2)/P(1) and P(2)/P(0) (two bridges against one and against none: the paper's
    "suppressed by three orders of magnitude" does not say against which)."""
    k = np.array(result["k"])
    seen = np.flatnonzero(np.max(result["p"], axis=0) > 0)
    kshow = k[: seen[-1] + 2]
    nt = len(result["t_over_e"])
    r20 = result.get("ratio_20", [None] * nt)  # older data files have P(2)/P(1) only
    r20_err = result.get("ratio_20_err", [None] * nt)
    with style():
        fig, ax = plt.subplots(figsize=(3.6, 3.6))
        lowest = 1.0
        for t_e, p, err, r, r_err, q, q_err in zip(
                result["t_over_e"], result["p"], result["p_err"], result["ratio_21"],
                result["ratio_21_err"], r20, r20_err, strict=True):
            p, err = np.array(p), np.array(err)
            ok = p > 0
            lowest = min(lowest, p[ok].min())
            label = rf"$T/E_{{\rm loss}}={t_e:g}$: $P_2/P_1={_pm(r, r_err)}$"
            if q is not None:
                label += rf", $P_2/P_0={_pm(q, q_err)}$"
            # a lower error bar past zero has no place on a log axis: clip it
            yerr = np.vstack([np.minimum(err[ok], 0.9 * p[ok]), err[ok]])
            ax.errorbar(k[ok], p[ok], yerr=yerr, marker="o", ms=3, capsize=2, label=label)
        ax.set_yscale("log")
        ax.set_ylim(lowest / 5, 2.0)
        ax.set_xlabel("liquid bonds per particle $k$")
        ax.set_ylabel("$P(k)$")
        ax.set_xticks(kshow)
        fig.legend(loc="outside lower center", fontsize=6.5, ncol=1)
        par = result["params"]
        ax.set_title(rf"3-D, $n\sigma^3={par['n_sigma3']:g}$, $N={par['n']}$, "
                     rf"$r_{{\rm crit}}={par['rcrit']:g}\sigma$")
    return fig


def free_cooling(result: dict):
    """Early free cooling T(t) of the wet gas against the mean-field law, with residuals."""
    t = np.array(result["t"])
    T, err, mf = (np.array(result[k]) for k in ("T", "T_err", "T_mean_field"))
    par = result["params"]
    with style():
        fig, (ax, res) = plt.subplots(2, 1, sharex=True, figsize=(3.4, 3.4),
                                      height_ratios=(3, 1.3))
        ax.plot(t, mf, "-", label="mean-field law")
        ax.errorbar(t, T, yerr=err, fmt="o", ms=3, capsize=2,
                    label=f"EDMD, {len(par['seeds'])} seeds")
        ax.set_ylabel(r"$T/T_0$")
        ax.legend(loc="upper right")
        ax.set_title(rf"free cooling, $D={par['dim']}$, $N={par['n']}$, "
                     rf"$E_{{\rm loss}}/T_0={par['eps0']:g}$")
        res.axhline(0.0, color="0.4", lw=0.8)
        res.errorbar(t, (T - mf) * 1e3, yerr=err * 1e3, fmt="o", ms=3, capsize=2, color="C1")
        res.set_ylabel(r"$10^3\,\Delta T/T_0$")
        res.set_xlabel(r"$t\ [\sigma\sqrt{m/T_0}]$")
    return fig


def kse_measured(result: dict):
    """Measured h_KS/(N nu_enc) against the dilute theory: absolute values (left) and the
    wet - dry increment at equal density and seed (right), paper and flux measure.

    The grey line is the literature's simulation of dry hard disks (van Beijeren et al.),
    not these data; a note gives the mean offset of the measured dry points from the
    theory (the velocity-space assumption, docs/paper-notes.md 22)."""
    eps = np.array(result["eps"], float)
    dens = np.array(result["density"], float)
    h, err = np.array(result["h"]), np.array(result["h_err"])
    x = np.log(1.0 / dens)
    xs = np.linspace(x.min() - 0.2, x.max() + 0.2, 50)
    par = result["params"]
    dry = int(np.flatnonzero(eps == 0)[0]) if np.any(eps == 0) else None
    styles = (("paper", "--"), ("flux", ":"))
    with style():
        fig, (ax, inc) = plt.subplots(1, 2, figsize=(7.0, 3.9))
        for k, e in enumerate(eps):
            c = f"C{k}"
            lab = "dry" if e == 0 else rf"$E_{{\rm loss}}/T={e:g}$"
            ax.errorbar(x, h[k], yerr=err[k], fmt="o", ms=3, capsize=2, color=c, label=lab)
            for measure, ls in styles:
                A, B = (result["theory"][measure][q][k] for q in ("A", "B"))
                ax.plot(xs, A * xs + B, ls, color=c, lw=0.9)
        lit = result.get("dry_literature")
        if lit:
            ax.plot(xs, lit["A"] * xs + lit["B"], "-", color="0.6", lw=0.9, zorder=0)
        ax.set_xlabel(rf"$\ln\,(1/n\sigma^{par['dim']})$")
        ax.set_ylabel(r"$h_{\rm KS}/(N\nu_{\rm enc})$")
        ax.set_title(rf"$D={par['dim']}$, $N={par['n']}$, square well "
                     rf"$r_{{\rm crit}}={par['rcrit']:g}\sigma$")
        first = ax.legend(fontsize=7, loc="upper left", title="points: this EDMD",
                          title_fontsize=7)
        ax.add_artist(first)
        keys = [plt.Line2D([], [], ls=ls, color="0.2", lw=0.9) for _, ls in styles]
        names = [f"theory, {m} measure" for m, _ in styles]
        if lit:
            keys.append(plt.Line2D([], [], color="0.6", lw=0.9))
            names.append(f"dry hard disks, literature simulations (B = {lit['B']:g}), "
                         "not these data")
        if dry is not None:
            th = result["theory"]["paper"]
            offset = h[dry] - (th["A"][dry] * x + th["B"][dry])
            keys.append(plt.Line2D([], [], ls="none"))
            names.append(f"note: the dry points lie {offset.mean():+.2f} above the theory "
                         "(paper measure) at every\ndensity, the theory's velocity-space "
                         "assumption (docs/paper-notes.md, 22)")
        fig.legend(keys, names, fontsize=7, loc="outside lower center", ncol=2,
                   handlelength=1.6)
        if dry is not None:
            inc.axhline(0.0, color="0.4", lw=0.8)
            for k, e in enumerate(eps):
                if e == 0:
                    continue
                c = f"C{k}"
                d = h[k] - h[dry]
                de = np.hypot(err[k], err[dry])
                inc.errorbar(x, d, yerr=de, fmt="o", ms=3, capsize=2, color=c,
                             label=rf"$E_{{\rm loss}}/T={e:g}$, EDMD")
                for measure, ls in styles:
                    t = result["theory"][measure]
                    dA = t["A"][k] - t["A"][dry]
                    dB = t["B"][k] - t["B"][dry]
                    inc.plot(xs, dA * xs + dB, ls, color=c, lw=0.9,
                             label=rf"$E_{{\rm loss}}/T={e:g}$, theory ({measure})")
            inc.set_xlabel(rf"$\ln\,(1/n\sigma^{par['dim']})$")
            inc.set_ylabel(r"$h_{\rm KS}/(N\nu_{\rm enc})$: wet $-$ dry")
            inc.set_title("wet $-$ dry, same density and seed")
            inc.legend(fontsize=7, loc="best")
    return fig


def transport_dilute(result: dict):
    """Measured transport of the dilute dry gas over Enskog: running D(t), eta(t),
    kappa(t) (left) and the fitted ratios against the exact dilute factors (right)."""
    t = np.array(result["t"])
    par = result["params"]
    names = (r"$D$", r"$\eta$", r"$\kappa$")
    with style():
        fig, (ax, bx) = plt.subplots(1, 2, figsize=(6.4, 3.0), width_ratios=(2, 1))
        for key, label in zip(("gk", "shear", "heat"), names, strict=True):
            ax.plot(t, result[key], label=label + r"$(t)/$Enskog")
        ax.axvspan(*result["fit_window"], color="0.9", zorder=0, label="fit window")
        ax.axhline(1.0, color="0.4", lw=0.8)
        ax.set_ylim(0.5, 1.5)
        ax.set_xlabel(r"$t\ [\sigma\sqrt{m/T}]$")
        ax.set_ylabel("running coefficient / Enskog (1st Sonine)")
        ax.legend(fontsize=7)
        x = np.arange(3)
        bx.errorbar(x, result["ratio"], yerr=result["ratio_err"], fmt="o", capsize=3,
                    label=f"EDMD, {result['blocks']} blocks")
        bx.plot(x, result["dilute_factor"], "_", ms=18, mew=2, label="exact dilute")
        bx.set_xticks(x, names)
        bx.axhline(1.0, color="0.4", lw=0.8)
        bx.set_ylabel("measured / Enskog")
        bx.legend(fontsize=7)
        fig.suptitle(rf"dry, $D={par['dim']}$, $N={par['n']}$, "
                     rf"$n\sigma^D={par['density']:g}$, {par['collisions']:.0e} collisions",
                     fontsize=8)
    return fig
