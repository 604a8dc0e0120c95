"""The measured KSE map: fit h_KS/(N nu_enc) = A ln(1/(n sigma^D)) + B + c n sigma^D.

Input is the Dataset that ``wetgas sweep gather`` writes for a ``lyapunov`` sweep: a
``density`` dimension (n sigma^D), usually ``seed``, and any others (``eloss_over_t``,
``rcrit``, ...), with the variables ``h_per_encounter``, ``h_per_encounter_error`` and the
theory's ``theory_paper_A``, ``theory_paper_B``, ``theory_flux_A``, ``theory_flux_B``.

Every (density, seed) task is one point of a weighted least-squares fit with its block
error.  Where the scatter between seeds exceeds the block errors (chi^2/dof > 1) the
parameter errors are scaled by sqrt(chi^2/dof) (the Birge ratio), so that an error bar is
never smaller than the data's own scatter says it is.  The density-correction term c n is
part of the fit by default: over n sigma^2 = 1e-3-0.1 the O(n) tilt (~0.03) is as large as
the whole wet increment of A, and an end-point slope without it would be biased by it.
"""

from __future__ import annotations

import math

import numpy as np

from wetgas.errors import ParameterError

THEORY_VARS = ("theory_paper_A", "theory_paper_B", "theory_flux_A", "theory_flux_B")
Y_VAR, E_VAR = "h_per_encounter", "h_per_encounter_error"


def fit_density_expansion(density, y, yerr, *, correction: bool = True) -> dict:
    """Weighted fit of y = A ln(1/n) + B (+ c n) to points (n, y +- yerr).

    Parameters
    ----------
    density : array_like, shape (P,)
        Reduced number densities n sigma^D > 0.
    y, yerr : array_like, shape (P,)
        Measured h_KS/(N nu) and their standard errors (> 0).  NaN points are dropped.
    correction : bool
        Include the linear density correction c n sigma^D.

    Returns
    -------
    dict
        ``A, B, c`` (c = 0 without the correction) with ``A_err, B_err, c_err``, the
        covariance ``cov`` of (A, B[, c]), ``chi2``, ``dof``, ``birge`` (the factor applied
        to the errors, >= 1) and ``points`` (the number of points used).
    """
    n, y, e = (np.asarray(a, dtype=float).ravel() for a in (density, y, yerr))
    if not (n.shape == y.shape == e.shape):
        raise ParameterError("density, y, yerr", (n.shape, y.shape, e.shape), "equal shapes")
    ok = np.isfinite(n) & np.isfinite(y) & np.isfinite(e)
    n, y, e = n[ok], y[ok], e[ok]
    if np.any(n <= 0) or np.any(e <= 0):
        raise ParameterError("density / yerr", "values <= 0", "densities and errors > 0")
    cols = [np.log(1.0 / n), np.ones_like(n)] + ([n] if correction else [])
    p = len(cols)
    if len(np.unique(n)) < p:
        raise ParameterError("density", f"{len(np.unique(n))} distinct values",
                             f"at least {p} distinct densities for {p} fit parameters")
    X = np.stack(cols, axis=1) / e[:, None]
    coef, *_ = np.linalg.lstsq(X, y / e, rcond=None)
    cov = np.linalg.inv(X.T @ X)
    chi2 = float(np.sum((X @ coef - y / e) ** 2))
    dof = len(y) - p
    birge = math.sqrt(chi2 / dof) if dof > 0 and chi2 > dof else 1.0
    cov = cov * birge**2
    err = np.sqrt(np.diag(cov))
    return {"A": float(coef[0]), "B": float(coef[1]), "c": float(coef[2]) if correction else 0.0,
            "A_err": float(err[0]), "B_err": float(err[1]),
            "c_err": float(err[2]) if correction else 0.0, "cov": cov, "chi2": chi2,
            "dof": dof, "birge": birge, "points": len(y)}


def _check_dataset(ds):
    missing = [v for v in (Y_VAR, E_VAR, *THEORY_VARS) if v not in ds]
    if missing or "density" not in ds.dims:
        raise ParameterError("dataset", sorted(ds.data_vars)[:8],
                             f"a gathered lyapunov sweep with a 'density' dimension and "
                             f"the variables {[Y_VAR, E_VAR, *THEORY_VARS]} "
                             f"(missing: {missing or ['density dimension']})")


def fit_map(ds, *, correction: bool = True):
    """Fit the density expansion at every point of the other grid dimensions.

    Parameters
    ----------
    ds : xarray.Dataset
        A gathered ``lyapunov`` sweep (see the module docstring).
    correction : bool
        Include the linear density correction in every fit.

    Returns
    -------
    xarray.Dataset
        Over the grid dimensions other than ``density`` and ``seed``: ``A, A_err, B, B_err,
        c, c_err, chi2, dof, birge, pvalue`` (the chi^2 probability of the fit) and the
        theory's ``A_paper, B_paper, A_flux, B_flux``
        (mean over the tasks; they do not depend on density or seed).  Where the grid has
        an ``eloss_over_t`` dimension containing 0, also the increments over the dry gas at
        the same other coordinates: ``dA, dA_err, dB, dB_err`` (independent fits, errors in
        quadrature), the theory's ``dA_paper, dA_flux, dB_paper, dB_flux``, and
        ``dpvalue``, the smaller chi^2 probability of the wet and the dry fit.
    """
    import xarray as xr
    from scipy.stats import chi2 as chi2_dist

    _check_dataset(ds)
    other = [d for d in ds[Y_VAR].dims if d not in ("density", "seed")]
    stacked = ds.stack(_point=other) if other else ds.expand_dims(_point=[0])
    names = ["A", "A_err", "B", "B_err", "c", "c_err", "chi2", "dof", "birge", "pvalue"]
    out = {k: [] for k in names + ["A_paper", "B_paper", "A_flux", "B_flux"]}
    for i in range(stacked.sizes["_point"]):
        sel = stacked.isel(_point=i)
        y, e = sel[Y_VAR], sel[E_VAR]
        dens = np.broadcast_to(sel["density"].values[:, None] if "seed" in y.dims
                               else sel["density"].values, y.shape)
        y = y.transpose("density", ...).values
        e = e.transpose("density", ...).values
        try:
            f = fit_density_expansion(dens, y, e, correction=correction)
            f["pvalue"] = float(chi2_dist.sf(f["chi2"], f["dof"])) if f["dof"] > 0 else 1.0
        except ParameterError:  # too few finished tasks at this grid point
            f = dict.fromkeys(names, math.nan)
        for k in names:
            out[k].append(f[k])
        for src, dst in zip(THEORY_VARS, ("A_paper", "B_paper", "A_flux", "B_flux"),
                            strict=True):
            vals = sel[src].values
            out[dst].append(float(np.nanmean(vals)) if np.isfinite(vals).any() else math.nan)
    coords = {"_point": stacked["_point"]} if other else {}
    fit = xr.Dataset({k: ("_point", np.array(v, dtype=float)) for k, v in out.items()},
                     coords=coords)
    fit = fit.unstack("_point") if other else fit.isel(_point=0, drop=True)
    if "eloss_over_t" in fit.dims and 0.0 in fit["eloss_over_t"].values:
        dry = fit.sel(eloss_over_t=0.0)
        for q in ("A", "B"):
            fit[f"d{q}"] = fit[q] - dry[q]
            fit[f"d{q}_err"] = np.sqrt(fit[f"{q}_err"] ** 2 + dry[f"{q}_err"] ** 2)
            fit[f"d{q}_err"] = fit[f"d{q}_err"].where(fit["eloss_over_t"] != 0.0, 0.0)
            for m in ("paper", "flux"):
                fit[f"d{q}_{m}"] = fit[f"{q}_{m}"] - dry[f"{q}_{m}"]
        fit["dpvalue"] = np.minimum(fit["pvalue"], dry["pvalue"])  # the worse of the two fits
    fit.attrs["model"] = ("h/(N nu_enc) = A ln(1/(n sigma^D)) + B"
                          + (" + c n sigma^D" if correction else ""))
    fit.attrs["errors"] = "weighted least squares, scaled by sqrt(chi2/dof) where that is > 1"
    return fit


#: Below this chi^2 probability a fit's form does not describe its data: no verdict.
MIN_PVALUE = 1e-3


def verdict(value: float, error: float, paper: float, flux: float, *, sigmas: float = 3.0,
            name: str = "A", pvalue: float = 1.0) -> str:
    """One sentence on what a measured value decides between the two measures and zero.

    "confirmed" is said only where the measurement agrees with one measure within
    ``sigmas`` standard errors and the other measure lies outside ``sigmas`` errors, and
    only where the fit behind it describes its data (chi^2 probability ``pvalue`` >=
    ``MIN_PVALUE``).  A verdict from the z values alone cannot see a fit-form systematic:
    refit sub-ranges and forms before quoting one (docs/kse-map.md does).
    """
    if not (math.isfinite(value) and math.isfinite(error) and error > 0):
        return f"{name}: no measurement"
    zp, zf, z0 = ((value - ref) / error for ref in (paper, flux, 0.0))
    head = (f"{name} = {value:.4f} +- {error:.4f} (paper {paper:.4f}: {zp:+.1f} sigma, "
            f"flux {flux:.4f}: {zf:+.1f} sigma, zero: {z0:+.1f} sigma)")
    if not pvalue >= MIN_PVALUE:
        return head + (f": the fit form does not describe the data (chi^2 probability "
                       f"{pvalue:.1g}); no verdict")
    ok_p, ok_f = abs(zp) < sigmas, abs(zf) < sigmas
    if ok_p and not ok_f:
        return head + ": the paper measure is confirmed, the flux measure excluded"
    if ok_f and not ok_p:
        return head + ": the flux measure is confirmed, the paper measure excluded"
    if ok_p and ok_f:
        return head + ": consistent with both measures; the data cannot tell them apart"
    return head + ": excluded by both measures"


def map_verdicts(fit) -> list[str]:
    """Verdicts for the wet increment of A (and of B) at every wet grid point of a fit."""
    if "dA" not in fit:
        return []
    lines = []
    flat = fit.stack(_p=[d for d in fit["dA"].dims]) if fit["dA"].dims else fit.expand_dims(_p=[0])
    for i in range(flat.sizes["_p"]):
        p = flat.isel(_p=i)
        if float(p["eloss_over_t"]) == 0.0:
            continue
        where = ", ".join(f"{d} = {float(p[d]):g}" for d in fit["dA"].dims)
        for q in ("A", "B"):
            lines.append(f"[{where}] " + verdict(float(p[f"d{q}"]), float(p[f"d{q}_err"]),
                                                 float(p[f"d{q}_paper"]),
                                                 float(p[f"d{q}_flux"]), name=f"d{q}",
                                                 pvalue=float(p["dpvalue"])))
    return lines


def seed_means(ds):
    """Per-density weighted means over seeds of h/(N nu_enc) with their errors (for plots).

    The error is the larger of the weighted-mean error and the seed scatter's standard
    error, so that neither block errors nor few seeds make it look too small.
    """
    y, e = ds[Y_VAR], ds[E_VAR]
    if "seed" not in y.dims:
        return y, e
    w = 1.0 / e**2
    mean = (w * y).sum("seed", skipna=True) / w.where(np.isfinite(y)).sum("seed")
    werr = 1.0 / np.sqrt(w.where(np.isfinite(y)).sum("seed"))
    count = np.isfinite(y).sum("seed")
    scatter = y.std("seed", ddof=1, skipna=True) / np.sqrt(count)
    return mean, np.maximum(werr, scatter.fillna(0.0))
