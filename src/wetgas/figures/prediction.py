"""The kinetic prediction of h_KS against the measured maps, beside the dilute theory: values
over density (top) and residuals (bottom), one column per (D, r_crit)."""

from __future__ import annotations

import numpy as np

from wetgas.figures.base import (
    ERROR_BARS,
    NU_ENC,
    bottom_legend,
    key,
    line,
    note,
    plt,
    points,
    provenance,
    style,
)

#: The accuracy the issue asks of a prediction up to E_loss/T = 0.1 (docs/kse-map.md).
TARGET = 0.03


def kinetic_prediction(data: dict):
    """Draw ``data`` (``benchmarks/kac_wet_map.py --figure``): ``rows``, each with ``dim``,
    ``rcrit``, ``eps``, ``density``, the measured ``edmd`` / ``edmd_error``, the
    ``prediction`` / ``prediction_error`` of ``theory kse --stretching kinetic``, the
    analytic ``theory_best`` / ``theory_paper`` and ``theory_kac`` (the flux measure with
    the Kac process' dry B); ``params`` for the footer."""
    rows = data["rows"]
    groups = sorted({(r["dim"], r["rcrit"]) for r in rows})
    epss = sorted({r["eps"] for r in rows})
    colour = {e: f"C{k}" for k, e in enumerate(epss)}
    with style():
        fig, axes = plt.subplots(2, len(groups), figsize=(3.6 * len(groups) + 0.4, 5.4),
                                 squeeze=False, sharex="col",
                                 gridspec_kw={"height_ratios": [1.6, 1.0]})
        for col, (dim, rc) in enumerate(groups):
            top, res = axes[0, col], axes[1, col]
            res.axhspan(-100 * TARGET, 100 * TARGET, color="0.9", zorder=0)
            res.axhline(0.0, **line("guide"))
            worst = {}
            for e in epss:
                sel = sorted((r for r in rows if (r["dim"], r["rcrit"], r["eps"])
                              == (dim, rc, e)), key=lambda r: -r["density"])
                if not sel:
                    continue
                c = colour[e]
                x = np.log(1.0 / np.array([r["density"] for r in sel]))
                m = np.array([r["edmd"] for r in sel])
                # a point with one finished seed has no seed error: drawn without a bar
                me = np.nan_to_num(np.array([r["edmd_error"] for r in sel], float))
                p = np.array([r["prediction"] for r in sel])
                pe = np.array([r["prediction_error"] for r in sel])
                lab = rf"$E_{{\rm loss}}/T={e:g}$"
                points(top, x, m, yerr=me, color=c, label=lab)
                points(top, x + 0.08, p, yerr=pe, kind="kac", color=c, mfc="none")
                for name, kind in (("theory_best", "theory_flux"),
                                   ("theory_paper", "theory_paper"),
                                   ("theory_kac", "theory")):
                    t = np.array([r[name] for r in sel])
                    top.plot(x, t, **line(kind, color=c, lw=1.0))
                    res.plot(x, 100 * (t / m - 1.0), **line(kind, color=c, lw=1.0))
                rel = 100 * (p / m - 1.0)
                rel_err = 100 * np.hypot(pe / m, p * me / m ** 2)
                points(res, x + 0.08, rel, yerr=rel_err, kind="kac", color=c, mfc="none")
                worst[e] = float(np.max(np.abs(rel)))
            top.set_yscale("log")
            top.set_ylabel(r"$h_{\rm KS}/(N\nu_{\rm enc})$")
            top.set_title(rf"$D={dim}$, square well $r_{{\rm crit}}={rc:g}\sigma$")
            top.legend(fontsize=6.5, loc="upper left", title="colour", title_fontsize=6.5)
            res.set_ylim(-95, 30)
            res.set_xlabel(rf"$\ln\,(1/n\sigma^{dim})$")
            res.set_ylabel("model / measured $-$ 1  (%)")
            ok = [e for e, w in worst.items() if w <= 100 * TARGET]
            bad = [e for e, w in worst.items() if w > 100 * TARGET]
            text = ("kinetic prediction within 3 % (grey band) at E/T = "
                    + ", ".join(f"{e:g}" for e in ok) if ok else "")
            if bad:
                text += ("\n" if text else "") + "; ".join(
                    f"E/T = {e:g}: off by up to {worst[e]:.0f} %" for e in bad)
            note(res, text, 0.03, 0.97, va="top", fontsize=6.3)
        bottom_legend(fig, [key("data"), key("kac", mfc="none"), key("theory_flux"),
                            key("theory_paper"), key("theory")],
                      ["EDMD tangent space, mean over seeds",
                       "kinetic prediction: wet Kac process, partners' shadow, "
                       f"{data['params'].get('kinetic_clusters', 'tree')} clusters, "
                       "its wet increment on the dry gas",
                       "theory, flux measure (best analytic)",
                       "theory, the paper's convention",
                       "theory with the molecular-chaos dry B (--stretching kac)"],
                      ncol=2, fontsize=6.5, handlelength=2.2)
        par = data["params"]
        provenance(fig, f"measured: {par['measured']}",
                   f"kinetic: N = {par['kinetic_n']}, {par['kinetic_collisions']}, seeds "
                   f"{par['kinetic_seeds']}, rescaling thermostat term kept (as measured)",
                   "theory lines: `theory kse` h_per_collision at each density plus the "
                   "rescaling thermostat's E_loss/2T (docs/assumptions.md 3)", NU_ENC,
                   ERROR_BARS + "; a measured point with one finished seed has none")
    return fig
