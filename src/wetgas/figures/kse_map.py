"""The measured KSE map against the dilute theory: h/(N nu_enc) over density, and the fitted
wet increments of A and B against both measures."""

from __future__ import annotations

import numpy as np

from wetgas.analysis.kse_map import fit_map, map_verdicts, seed_means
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
    theory_choices,
    thermostat_text,
)

#: The end of a verdict (wetgas.analysis.kse_map.verdict) -> a word for the tally.
_OUTCOMES = {"flux measure is confirmed": "flux measure confirmed",
             "paper measure is confirmed": "paper measure confirmed",
             "cannot tell them apart": "both consistent",
             "excluded by both": "both excluded",
             "no verdict": "no verdict (fit form fails)",
             "no measurement": "no measurement"}


def _line_legend(fig):
    return bottom_legend(
        fig, [key("data"), key("fit"), key("theory_flux"), key("theory_paper")],
        ["EDMD tangent space (mean over seeds)",
         r"fit $A\ln[1/(n\sigma^D)]+B+c\,n\sigma^D$",
         "theory, flux measure (best estimate)", "theory, the paper's convention"], ncol=4,
        fontsize=6.5, handlelength=2.2)


def _one(ds, name, missing="?"):
    """The single value of ``name`` over the finished tasks (an attribute or a variable),
    the sorted distinct values joined with '/', or ``missing`` ('?': not in the data)."""
    if name in ds.attrs:
        return str(ds.attrs[name])
    if name not in ds:
        return missing
    v = np.unique(ds[name].values[np.isfinite(ds[name].values)]
                  if ds[name].dtype.kind == "f" else ds[name].values)
    return "/".join(f"{x:g}" if isinstance(x, float) else str(x) for x in v)


def _provenance(fig, ds):
    """Model, D, N, thermostat, run length and both theory conventions, from the Dataset."""
    models = np.atleast_1d(ds["model"].values) if "model" in ds.coords else []
    names = {"dry": "dry (elastic hard cores)", "minimal": "minimal (square well)"}
    model = " and ".join(names.get(str(m), str(m)) for m in dict.fromkeys(models)) or (
        "model " + str(_one(ds, "model")))
    seeds = ds.sizes.get("seed", 1)
    conv = []
    for m in ("paper", "flux"):
        head = f"theory_{m}_choices_"
        ch = {k[len(head):]: v for k, v in ds.attrs.items() if k.startswith(head)}
        if f"{head}c_eps" in ds:
            ch["c_eps"] = _one(ds, f"{head}c_eps")
        if ch:
            conv.append(f"{m} line: {theory_choices(ch)}")
    dry = "model" in ds.coords and "dry" in models
    provenance(fig, f"EDMD tangent space (wetgas lyapunov sweep), {model}",
               f"D = {_one(ds, 'dim')}, N = {_one(ds, 'n')}, "
               f"{_one(ds, 'lyapunov_k')} tangent vectors",
               thermostat_text(_one(ds, "thermostat", None)
                               or _one(ds, "config_thermostat"),
                               every="at every re-orthonormalisation", dry=dry),
               f"{_one(ds, 'lyapunov_collisions')} collisions per task after "
               f"{_one(ds, 'lyapunov_transient')} transient, {_one(ds, 'lyapunov_blocks')} "
               f"blocks, {seeds} seeds per point", NU_ENC,
               "theory (kse_coefficients): " + "; ".join(conv), ERROR_BARS)


def _verdict_note(fit) -> str:
    """The 3-sigma verdicts on the wet increment of A, counted (analysis.kse_map.verdict)."""
    tally: dict[str, int] = {}
    for v in map_verdicts(fit):
        if "] dA" not in v:
            continue
        word = next((w for end, w in _OUTCOMES.items() if end in v), "no verdict")
        tally[word] = tally.get(word, 0) + 1
    if not tally:
        return ""
    return (r"$\Delta A$ at 3$\sigma$:" + "".join(
        f"\n{n} {'point' if n == 1 else 'points'}: {w}" for w, n in tally.items()))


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
        fig, (ax, axa, axb) = plt.subplots(1, 3, figsize=(7.4, 3.2), layout="constrained")
        for c, e in enumerate(eps):
            col = f"C{c}"
            f = pick(fit, e, rc_show)
            x = np.log(1.0 / ds["density"].values)
            points(ax, x, pick(mean, e, rc_show), yerr=pick(err, e, rc_show), color=col, ms=3.5,
                   label=rf"$E_{{\rm loss}}/T={e:g}$" if e is not None else None)
            n = np.exp(-xs)
            ax.plot(xs, float(f["A"]) * xs + float(f["B"]) + float(f["c"]) * n,
                    **line("fit", color=col))
            ax.plot(xs, float(f["A_flux"]) * xs + float(f["B_flux"]),
                    **line("theory_flux", color=col, lw=1.0))
            ax.plot(xs, float(f["A_paper"]) * xs + float(f["B_paper"]),
                    **line("theory_paper", color=col, lw=1.0))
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
                    points(panel, e_ax, f[f"d{q}"], yerr=f[f"d{q}_err"], color=col, ms=3.5,
                           label=(rf"from the fits, $r_{{\rm crit}}={rc:g}\sigma$"
                                  if rc is not None else "from the fits"))
                    panel.plot(e_ax, f[f"d{q}_flux"], **line("theory_flux", color=col, lw=1.0))
                    panel.plot(e_ax, f[f"d{q}_paper"], **line("theory_paper", color=col,
                                                              lw=1.0))
                panel.axhline(0.0, **line("guide"))
                panel.set_xlabel(r"$E_{\rm loss}/T$")
                panel.set_ylabel(label)
                panel.legend(loc="upper left" if panel is axa else "best", fontsize=6)
            axa.set_title(r"(b) wet increment of $A_D$", fontsize=8)
            axb.set_title(r"(c) wet increment of $B_D$", fontsize=8)
            verdicts = _verdict_note(fit)
            if verdicts:
                # below panel (b)'s legend, one entry per r_crit
                note(axa, verdicts, 0.03, 0.96 - 0.075 * len(rcs), fontsize=6.3)
        else:
            for panel in (axa, axb):
                panel.set_axis_off()
        _provenance(fig, ds)
    return fig
