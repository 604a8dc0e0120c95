"""The paper's two assumptions, measured (issue 11): figures of stored results only.

``result`` is the dict of :func:`wetgas.analysis.measure.assumptions_figure_data`
(JSON-able): a histogram of x_i/l from one dry run with both predicted densities, and
<ln x_i/l> over density with the molecular-chaos and the paper's values.
"""

from __future__ import annotations

import numpy as np

from wetgas.figures.base import plt, style


def collision_ensemble(result: dict):
    """(a) P(x_i/l) measured against Eq. (average) and the collision ensemble;
    (b) <ln x_i/l> against density, dry D = 2 and 3, with both predictions."""
    h = result["histogram"]
    with style():
        fig, (ax, bx) = plt.subplots(1, 2, figsize=(7.0, 3.2))
        x = np.array(h["x"])
        ax.plot(x, h["pdf"], "o", ms=2.5, label=f"EDMD, {h['label']}")
        ax.plot(x, h["pdf_collision"], "-", label="molecular chaos, real collisions")
        ax.plot(x, h["pdf_paper"], "--", label="paper's Eq. (average)")
        ax.set_yscale("log")
        ax.set_xlabel(r"$x_{\rm i}/l$")
        ax.set_ylabel(r"$P(x_{\rm i}/l)$")
        ax.legend(fontsize=6.5)
        ax.set_title("(a) free distance of colliding pairs", fontsize=8)
        for dim, marker in ((2, "o"), (3, "s")):
            pts = [p for p in result["density_scan"] if p["dim"] == dim]
            if not pts:
                continue
            n = np.array([p["density"] for p in pts])
            y = np.array([p["mean_ln_xi_over_l"] for p in pts])
            e = np.array([p["mean_ln_xi_over_l_error"] for p in pts])
            line = bx.errorbar(n, y, yerr=e, fmt=marker, ms=3, capsize=2,
                               label=f"EDMD, D = {dim}")
            c = line[0].get_color()
            bx.axhline(pts[0]["chaos"], color=c, lw=0.8, label=f"molecular chaos, D = {dim}")
            bx.axhline(pts[0]["paper"], color=c, lw=0.8, ls="--",
                       label=f"paper's ensemble, D = {dim}")
        bx.set_xscale("log")
        bx.set_xlabel(r"$n\sigma^D$")
        bx.set_ylabel(r"$\langle \ln x_{\rm i}/l \rangle$")
        bx.legend(fontsize=6)
        bx.set_title(r"(b) $\langle \ln x_{\rm i}/l\rangle$, dry gas", fontsize=8)
    return fig


def b_chain(result: dict):
    """B_2 of dry hard disks: the Kac process' spectrum (molecular chaos, exact stretching)
    and the EDMD measurement against the analytic theory in both conventions."""
    with style():
        fig, ax = plt.subplots(figsize=(4.6, 3.4))
        for key, marker, label in (
                ("kac", "s", f"Kac process, N = {result['params']['n']} (molecular chaos, "
                             "exact tangent dynamics)"),
                ("edmd", "o", f"EDMD, N = {result['edmd_n']} (rescaling thermostat)")):
            pts = result[key]
            if pts:
                ax.errorbar([p["density"] for p in pts], [p["B"] for p in pts],
                            yerr=[p["B_error"] for p in pts], fmt=marker, ms=3.5, capsize=2,
                            label=label)
        lit = result["literature"]
        ax.axhline(lit["B"], color="0.3", lw=0.8, ls=":",
                   label=f"literature, simulations ({lit['source']})")
        ax.axhline(result["theory"]["best"], color="C2", lw=0.9,
                   label="velocity-space theory, ensemble of real collisions")
        ax.axhline(result["theory"]["paper"], color="C3", lw=0.9, ls="--",
                   label="velocity-space theory, the paper's ensemble")
        ax.set_xscale("log")
        ax.set_xlabel(r"$n\sigma^2$")
        ax.set_ylabel(r"$B_2 = h_{\rm KS}/(N\nu) - \frac{1}{2}\ln(1/n\sigma^2)$")
        ax.set_ylim(-0.8, 1.1)
        ax.legend(fontsize=6, loc="center right")
        ax.set_title(r"Dry hard disks: where $B_2$ goes wrong", fontsize=8)
    return fig
