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
