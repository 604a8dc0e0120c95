"""The paper's two assumptions, measured (issue 11): figures of stored results only.

``result`` is the dict of :func:`wetgas.analysis.measure.assumptions_figure_data`
(JSON-able): a histogram of x_i/l from one dry run with both predicted densities, and
<ln x_i/l> over density with the molecular-chaos and the paper's values.
"""

from __future__ import annotations

import numpy as np

from wetgas.figures.base import (
    ERROR_BARS,
    bottom_legend,
    key,
    line,
    note,
    plt,
    points,
    provenance,
    style,
    thermostat_text,
)


def collision_ensemble(result: dict):
    """(a) P(x_i/l) measured against Eq. (average) and the collision ensemble;
    (b) <ln x_i/l> against density, dry D = 2 and 3, with both predictions."""
    h = result["histogram"]
    scan = result["density_scan"]
    par = result["params"]
    dims = sorted({p["dim"] for p in scan})
    color = {dim: f"C{i}" for i, dim in enumerate(dims)}
    with style():
        fig, (ax, bx) = plt.subplots(1, 2, figsize=(7.0, 3.2))
        x = np.array(h["x"])
        c2 = color.get(2, "C0")
        points(ax, x, h["pdf"], color=c2, ms=3.0)
        ax.plot(x, h["pdf_collision"], **line("theory_flux", color=c2))
        ax.plot(x, h["pdf_paper"], **line("theory_paper", color=c2))
        ax.set_yscale("log")
        ax.set_xlabel(r"$x_{\rm i}/l$")
        ax.set_ylabel(r"$P(x_{\rm i}/l)$")
        ax.set_title(f"(a) free distance of colliding pairs, {h['label']}", fontsize=8)
        spread = {}
        for dim in dims:
            pts = [p for p in scan if p["dim"] == dim]
            n = np.array([p["density"] for p in pts])
            y = np.array([p["mean_ln_xi_over_l"] for p in pts])
            e = np.array([p["mean_ln_xi_over_l_error"] for p in pts])
            c = color[dim]
            points(bx, n, y, yerr=e, color=c, label=f"D = {dim}")
            bx.axhline(pts[0]["chaos"], **line("theory_flux", color=c))
            bx.axhline(pts[0]["paper"], **line("theory_paper", color=c))
            spread[dim] = (y - pts[0]["chaos"], y - pts[0]["paper"])
        bx.set_xscale("log")
        bx.set_xlabel(r"$n\sigma^D$")
        bx.set_ylabel(r"$\langle \ln x_{\rm i}/l \rangle$")
        lo, hi = bx.get_ylim()
        bx.set_ylim(lo, hi + 0.12 * (hi - lo))  # a row for the colour legend
        bx.legend(loc="upper left", ncol=len(dims), fontsize=6.5)
        bx.set_title(r"(b) $\langle \ln x_{\rm i}/l\rangle$ over density, dry gas", fontsize=8)
        chaos = np.concatenate([s[0] for s in spread.values()])
        paper = np.concatenate([s[1] for s in spread.values()])
        note(bx, "measured minus molecular chaos: "
             f"{chaos.min():+.2f} to {chaos.max():+.2f}\n"
             f"measured minus the paper's ensemble: {paper.min():+.2f} to {paper.max():+.2f}"
             "\nthe colliding pairs follow real collisions,\nnot the paper's ensemble",
             0.97, 0.40, ha="right")
        bottom_legend(fig, [key("data"), key("theory_flux"), key("theory_paper")],
                      ["EDMD, this run", "molecular chaos over real collisions (flux measure)",
                       "the paper's Eq. (average) (paper measure)"], ncol=3)
        first = {dim: next(p for p in scan if p["dim"] == dim) for dim in dims}
        ns = ", ".join(f"D = {dim}: N = {first[dim]['n']} (warm-up {first[dim]['warmup']:,} "
                       "collisions)" for dim in dims)
        provenance(fig, "EDMD of dry elastic hard disks (D = 2) and spheres (D = 3)", ns,
                   thermostat_text(par.get("thermostat", "none")),
                   f"{par['collisions']:,} collisions per density, seed {par['seed']}",
                   "theory: the pair ensemble's two measures (paper and flux)")
    return fig


def b_chain(result: dict):
    """B_2 of dry hard disks: the Kac process' spectrum (molecular chaos, exact stretching)
    and the EDMD measurement against the analytic theory in both conventions.

    A broken y axis: the measurements (upper panel, their error bars visible) lie about one
    unit above the theory (lower panel)."""
    lit = result["literature"]
    th = result["theory"]
    par = result["params"]
    ep = result.get("edmd_params") or {}
    measured = [p for k in ("kac", "edmd") for p in result[k]]
    hi = [p["B"] + p["B_error"] for p in measured] + [lit["B"]]
    lo = [p["B"] - p["B_error"] for p in measured] + [lit["B"]]
    pad_hi = 0.25 * (max(hi) - min(lo))
    with style():
        fig, (up, dn) = plt.subplots(2, 1, sharex=True, figsize=(4.6, 4.0),
                                     height_ratios=(2, 1.2))
        for k, kind, label, c in (
                ("kac", "kac", f"Kac process, N = {par['n']} (molecular chaos, exact tangent "
                               "dynamics)", "C0"),
                ("edmd", "data", f"EDMD, N = {result['edmd_n']} (this run)", "C1")):
            pts = result[k]
            if pts:
                points(up, [p["density"] for p in pts], [p["B"] for p in pts],
                       yerr=[p["B_error"] for p in pts], kind=kind, color=c, label=label)
        up.axhline(lit["B"], **line("literature",
                                    label=f"literature simulations ({lit['source']})"))
        dn.axhline(th["best"], **line("theory_flux", color="C2",
                                      label="velocity-space theory, real collisions "
                                            "(flux measure, best estimate)"))
        dn.axhline(th["paper"], **line("theory_paper", color="C3",
                                       label="velocity-space theory, the paper's "
                                             "convention"))
        up.set_ylim(min(lo) - pad_hi, max(hi) + pad_hi)
        tlo, thi = min(th.values()), max(th.values())
        tpad = max(0.5 * (thi - tlo), 0.05)
        dn.set_ylim(tlo - tpad, thi + 5 * tpad)  # room for the note above the lines
        # the break: no spine between the panels, slanted marks on both axes
        up.spines.bottom.set_visible(False)
        dn.spines.top.set_visible(False)
        up.tick_params(bottom=False, labelbottom=False, which="both")
        dn.tick_params(top=False, which="both")
        for ax, y, dy in ((up, 0.0, 0.04), (dn, 1.0, 0.04 * 2 / 1.2)):  # same slant
            for x in (0.0, 1.0):
                ax.plot([x - 0.015, x + 0.015], [y - dy, y + dy], transform=ax.transAxes,
                        clip_on=False, **line("guide", color="k", lw=0.8))
        dn.set_xscale("log")
        dn.set_xlabel(r"$n\sigma^2$")
        up.set_ylabel(r"$B_2 = h_{\rm KS}/(N\nu) - \ln(1/n\sigma^2)/2$")
        up.yaxis.set_label_coords(-0.13, -0.05)  # centred on both panels
        gap = np.mean([p["B"] for p in measured]) - th["best"]
        up.set_title(rf"Dry hard disks: the measured $B_2$ lies {gap:.1f} above the "
                     "velocity-space theory", fontsize=8)
        handles = [h for a in (up, dn) for h in a.get_legend_handles_labels()[0]]
        labels = [t for a in (up, dn) for t in a.get_legend_handles_labels()[1]]
        bottom_legend(fig, handles, labels, fontsize=6.5)
        agree = max(abs(p["B"] - lit["B"]) for p in measured)
        note(dn, f"Kac process, EDMD and literature agree within {agree:.2f}: with molecular "
             "chaos exact,\nthe gap is the theory's stretching (its velocity-space "
             "assumption),\nnot the collision statistics", 0.02, 0.96, fontsize=6.2)
        kac_part = (f"Kac process: D = 2, N = {par['n']}, {par['collisions']:,} collisions "
                    f"per density, seed {par['seed']}")
        edmd_part = (f"EDMD: D = 2, N = {result['edmd_n']}, dry hard disks, "
                     f"{thermostat_text(ep.get('thermostat'), dry=True)}, "
                     f"{ep['collisions']:,} collisions per density after "
                     f"{ep['transient']:,} transient, seed {ep['seed']}" if result["edmd"] and ep
                     else "")
        provenance(fig, kac_part, edmd_part,
                   ERROR_BARS + " (block means)",
                   "theory: kse_coefficients(D = 2, E_loss/T = 0), convention 'paper' and "
                   "'best'")
    return fig
