"""The measured KSE map against the dilute theory: h/(N nu_enc) over density, and the fitted
wet increments of A and B against both measures."""

from __future__ import annotations

import numpy as np

from wetgas.analysis.kse_map import fit_map, seed_means
from wetgas.figures.base import plt, style


def _line_legend(fig):
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color="0.3", marker="o", ls="", ms=3,
                      label="EDMD tangent space (mean over seeds)"),
               Line2D([], [], color="0.3", ls="-",
                      label=r"fit $A\ln[1/(n\sigma^D)]+B+c\,n\sigma^D$"),
               Line2D([], [], color="0.3", ls="--", label="theory, flux measure"),
               Line2D([], [], color="0.3", ls=":", label="theory, paper measure")]
    return fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=6.5, frameon=False)


def kse_map(ds, fit=None):
    """Three panels from a gathered ``lyapunov`` sweep (see :mod:`wetgas.analysis.kse_map`).

    (a) h_KS/(N nu_enc) against ln(1/(n sigma^D)) for every E_loss/T at one r_crit (the
    middle one), with the fits and the theory's lines in both measures; (b) the wet
    increment of the leading coefficient, Delta A = A(E/T) - A(0), against E_loss/T for
    every r_crit; (c) the same for B.
    """
    fit = fit_map(ds) if fit is None else fit
    mean, err = seed_means(ds)
    eps = np.atleast_1d(ds["eloss_over_t"].values) if "eloss_over_t" in ds.dims else [None]
    rcs = np.atleast_1d(ds["rcrit"].values) if "rcrit" in ds.dims else [None]
    rc_show = rcs[len(rcs) // 2]
    dim = int(np.nanmax(ds["dim"].values)) if "dim" in ds else None
    xs = np.log(1.0 / np.geomspace(float(ds["density"].min()), float(ds["density"].max()), 60))

    def pick(da, e, rc):
        sel = {}
        if e is not None and "eloss_over_t" in da.dims:
            sel["eloss_over_t"] = e
        if rc is not None and "rcrit" in da.dims:
            sel["rcrit"] = rc
        return da.sel(sel)

    with style():
        fig, (ax, axa, axb) = plt.subplots(1, 3, figsize=(7.4, 3.0), layout="constrained")
        fig.get_layout_engine().set(rect=(0, 0.07, 1, 0.93))
        for c, e in enumerate(eps):
            col = f"C{c}"
            f = pick(fit, e, rc_show)
            x = np.log(1.0 / ds["density"].values)
            ax.errorbar(x, pick(mean, e, rc_show), yerr=pick(err, e, rc_show), fmt="o", ms=3,
                        capsize=2, color=col,
                        label=rf"$E_{{\rm loss}}/T={e:g}$" if e is not None else None)
            n = np.exp(-xs)
            ax.plot(xs, float(f["A"]) * xs + float(f["B"]) + float(f["c"]) * n, "-", color=col)
            ax.plot(xs, float(f["A_flux"]) * xs + float(f["B_flux"]), "--", color=col, lw=0.9)
            ax.plot(xs, float(f["A_paper"]) * xs + float(f["B_paper"]), ":", color=col, lw=0.9)
        ax.set_xlabel(r"$\ln\,[1/(n\sigma^D)]$")
        ax.set_ylabel(r"$h_{\rm KS}/(N\nu_{\rm enc})$")
        if rc_show is None and "theory_r_crit" in ds:  # one r_crit, not a grid dimension
            rc_wet = ds["theory_r_crit"].where(ds["theory_eps"] > 0).values  # dry: no r_crit
            rc_one = np.unique(rc_wet[np.isfinite(rc_wet)])
            rc_show = float(rc_one[0]) if rc_one.size == 1 else None
        parts = ([rf"$D={dim}$"] if dim else []) + (
            [rf"$r_{{\rm crit}}={rc_show:g}\sigma$"] if rc_show is not None else [])
        ax.set_title(" ".join(["(a)", ", ".join(parts)]), fontsize=8)
        ax.legend(loc="upper left", fontsize=6)
        _line_legend(fig)
        if "dA" in fit:
            for panel, q, label in ((axa, "A", r"$\Delta A = A(E_{\rm loss}/T) - A(0)$"),
                                    (axb, "B", r"$\Delta B = B(E_{\rm loss}/T) - B(0)$")):
                for c, rc in enumerate(rcs):
                    f = pick(fit, None, rc)
                    e_ax = f["eloss_over_t"].values
                    col = f"C{c}"
                    panel.errorbar(e_ax, f[f"d{q}"], yerr=f[f"d{q}_err"], fmt="o", ms=3,
                                   capsize=2, color=col,
                                   label=(rf"fit, $r_{{\rm crit}}={rc:g}\sigma$"
                                          if rc is not None else "fit"))
                    panel.plot(e_ax, f[f"d{q}_flux"], "--", color=col, lw=0.9)
                    panel.plot(e_ax, f[f"d{q}_paper"], ":", color=col, lw=0.9)
                panel.axhline(0.0, color="0.6", lw=0.6)
                panel.set_xlabel(r"$E_{\rm loss}/T$")
                panel.set_ylabel(label)
                panel.legend(loc="best", fontsize=6)
            axa.set_title(r"(b) wet increment of $A_D$", fontsize=8)
            axb.set_title(r"(c) wet increment of $B_D$", fontsize=8)
        else:
            for panel in (axa, axb):
                panel.set_axis_off()
    return fig
