"""Figures of simulation results: they draw stored experiment results, nothing more."""

from __future__ import annotations

import numpy as np

from wetgas.figures.base import plt, style


def bond_numbers(result: dict):
    """The paper's bond-number figure: P(k) at n sigma^3 = 0.074 for several T/E_loss."""
    k = np.array(result["k"])
    seen = np.flatnonzero(np.max(result["p"], axis=0) > 0)
    kshow = k[: seen[-1] + 2]
    with style():
        fig, ax = plt.subplots()
        for t_e, p, err, r, r_err in zip(result["t_over_e"], result["p"], result["p_err"],
                                         result["ratio_21"], result["ratio_21_err"],
                                         strict=True):
            p, err = np.array(p), np.array(err)
            ok = p > 0
            ax.errorbar(k[ok], p[ok], yerr=err[ok], marker="o", ms=3, capsize=2,
                        label=rf"$T/E_{{\rm loss}}={t_e:g}$: $P(2)/P(1)={r:.3f}\pm{r_err:.3f}$")
        ax.set_yscale("log")
        ax.set_xlabel("liquid bonds per particle $k$")
        ax.set_ylabel("$P(k)$")
        ax.set_xticks(kshow)
        ax.legend(loc="upper right", fontsize=6.5)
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
