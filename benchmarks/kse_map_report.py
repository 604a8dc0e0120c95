"""The fit table of a gathered KSE-map sweep (docs/kse-map.md), and optionally its figure.

Usage::

    python benchmarks/kse_map_report.py docs/data/kse_map_2d_session.nc
    python benchmarks/kse_map_report.py FILE.nc --figure docs/figures --json
    python benchmarks/kse_map_report.py FILE.nc --min-density 0.006   # a sub-range
    python benchmarks/kse_map_report.py FILE.nc --max-eloss 0.1 --figure DIR --name NAME
    python benchmarks/kse_map_report.py FILE.nc --add OTHER.nc        # more E_loss/T
    python benchmarks/kse_map_report.py --self-check                  # synthetic data

Prints, per E_loss/T (and r_crit): the fitted A, B, c of h/(N nu_enc) = A ln(1/n) + B
+ c n with and without the O(n) term, chi^2/dof and the Birge factor, the theory's A and B
in both measures, the wet - dry increments dA, dB with their z-scores against both
measures and against zero (wetgas.analysis.kse_map.fit_map / map_verdicts), and per
density: the seed means, the seeds' scatter against their block errors (a Birge factor
per point), cores per capture and the replay mismatch.

Cross-check of dA (independent of fitting wet and dry separately): at every density the
wet - dry difference of the seed means, fitted with the same model; a correlated error
common to the wet and dry points of one density would show up as a difference between
the two routes.

``--self-check`` runs the same code on a synthetic dataset of known A, B, c with
Gaussian noise of known size (fixed seed) and fails unless the fit recovers them within
3 of its errors and the seed Birge factors are near 1.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np


def _sorted(ds):
    for d in ("eloss_over_t", "density", "rcrit"):
        if d in ds.dims:
            ds = ds.sortby(d)
    return ds


def _restrict(ds, lo, hi):
    keep = (ds["density"] >= lo) & (ds["density"] <= hi)
    return ds.isel(density=np.flatnonzero(keep.values))


def seed_birge(ds):
    """Per grid point: sqrt(chi^2/(m-1)) of the m seeds about their weighted mean.

    1 means the block errors describe the seed-to-seed scatter; > 1 means they
    understate it.  Returns a DataArray over the non-seed dimensions and the pooled
    value over all points (sqrt of total chi^2 / total dof).
    """
    y, e = ds["h_per_encounter"], ds["h_per_encounter_error"]
    w = 1.0 / e**2
    ok = np.isfinite(y) & np.isfinite(e)
    w = w.where(ok, 0.0)
    mean = (w * y.fillna(0.0)).sum("seed") / w.sum("seed")
    chi2 = (w * (y.fillna(0.0) - mean) ** 2).sum("seed")
    dof = ok.sum("seed") - 1
    ratio = np.sqrt(chi2 / dof.where(dof > 0))
    pooled = math.sqrt(float(chi2.where(dof > 0).sum()) / max(int(dof.where(dof > 0).sum()), 1))
    return ratio, pooled


def difference_fit(ds, correction):
    """dA, dB from fitting the per-density wet - dry differences of the seed means."""
    from wetgas.analysis.kse_map import fit_density_expansion, seed_means

    mean, err = seed_means(ds)
    out = {}
    for e in ds["eloss_over_t"].values:
        if e == 0.0:
            continue
        d = mean.sel(eloss_over_t=e) - mean.sel(eloss_over_t=0.0)
        de = np.sqrt(err.sel(eloss_over_t=e) ** 2 + err.sel(eloss_over_t=0.0) ** 2)
        dims = [x for x in d.dims if x != "density"]
        d = d.transpose("density", *dims)
        de = de.transpose("density", *dims)
        for idx in np.ndindex(*[d.sizes[x] for x in dims]):
            sel = dict(zip(dims, idx, strict=True))
            dv, dev = d.isel(sel).values, de.isel(sel).values
            try:
                f = fit_density_expansion(ds["density"].values, dv, dev, correction=correction)
            except Exception as exc:  # too few finished densities
                f = {"error": str(exc)}
            key = (float(e),) + tuple(float(d[x].values[i]) for x, i in sel.items())
            out[key] = f
    return out


def jackknife(ds, correction):
    """Seed-jackknife errors of A and dA: refit with each seed left out in turn.

    An error estimate that uses neither the block errors nor the Birge scaling (only the
    spread of the leave-one-seed-out fits); with m seeds it has m - 1 degrees of freedom.
    """
    from wetgas.analysis.kse_map import fit_map

    m = ds.sizes.get("seed", 0)
    if m < 3:
        return {}
    fits = [fit_map(ds.isel(seed=[j for j in range(m) if j != i]), correction=correction)
            for i in range(m)]
    out = {}
    for q in ("A", "dA", "B", "dB"):
        if q not in fits[0]:
            continue
        vals = np.stack([f[q].values for f in fits])
        err = np.sqrt((m - 1) / m * ((vals - vals.mean(0)) ** 2).sum(0))
        out[q] = {"coords": [float(x) for x in np.atleast_1d(fits[0]["eloss_over_t"].values)]
                  if "eloss_over_t" in fits[0].dims else None,
                  "err": np.atleast_1d(err).tolist()}
    return out


def rattle_fits(ds) -> dict:
    """Exploratory: the wet fits with a term g (R - 1), R = cores per capture of each task.

    R - 1 counts the core collisions inside bound pairs per capture (~ 1/n at low
    density); g is then the entropy per such collision beyond the binary picture.  A
    post-hoc form, not the theory's: it shows whether the excess follows the rattling.
    Fits A ln(1/n) + B + g (R - 1) and A ln(1/n) + B + c n + g (R - 1) per E_loss/T, with
    Birge-scaled errors; dA against the dry fit with the O(n) term.
    """
    from wetgas.analysis.kse_map import fit_density_expansion

    def wls(cols, y, e):
        X = np.stack(cols, axis=1) / e[:, None]
        coef, *_ = np.linalg.lstsq(X, y / e, rcond=None)
        chi2 = float(np.sum((X @ coef - y / e) ** 2))
        dof = len(y) - len(cols)
        birge = math.sqrt(chi2 / dof) if dof > 0 and chi2 > dof else 1.0
        err = np.sqrt(np.diag(np.linalg.inv(X.T @ X))) * birge
        return coef, err, chi2, dof

    def flat(d):
        n = np.broadcast_to(d["density"].values[:, None], (d.sizes["density"], d.sizes["seed"]))
        y = d["h_per_encounter"].transpose("density", "seed").values
        e = d["h_per_encounter_error"].transpose("density", "seed").values
        r = (d["collision_frequency"] / d["encounter_frequency"]).transpose(
            "density", "seed").values
        ok = np.isfinite(y) & np.isfinite(e) & np.isfinite(r)
        return n[ok], y[ok], e[ok], r[ok]

    n, y, e, _ = flat(ds.sel(eloss_over_t=0.0))
    dry = fit_density_expansion(n, y, e, correction=True)
    out = {}
    for ev in ds["eloss_over_t"].values:
        if ev == 0.0:
            continue
        n, y, e, r = flat(ds.sel(eloss_over_t=ev))
        if r.size == 0 or np.ptp(r) == 0.0:  # nothing finished, or no rattling
            continue
        base = [np.log(1.0 / n), np.ones_like(n)]
        for label, cols in (("g", base + [r - 1.0]), ("c+g", base + [n, r - 1.0])):
            if len(np.unique(n)) < len(cols):
                continue
            coef, err, chi2, dof = wls(cols, y, e)
            out[f"{ev:g} {label}"] = {
                "A": float(coef[0]), "A_err": float(err[0]), "g": float(coef[-1]),
                "g_err": float(err[-1]), "chi2": chi2, "dof": dof,
                "dA": float(coef[0] - dry["A"]),
                "dA_err": float(math.hypot(err[0], dry["A_err"]))}
    return out


def report(ds, *, lo=0.0, hi=math.inf) -> dict:
    """Every number docs/kse-map.md quotes, as one JSON-able dict."""
    from wetgas.analysis.kse_map import fit_map, map_verdicts, seed_means

    ds = _restrict(_sorted(ds), lo, hi)
    res = {"densities": [float(x) for x in ds["density"].values], "fits": {}}
    for label, corr in (("with_c", True), ("without_c", False)):
        fit = fit_map(ds, correction=corr)
        rows = []
        flat = fit.stack(_p=list(fit["A"].dims)) if fit["A"].dims else fit.expand_dims(_p=[0])
        for i in range(flat.sizes["_p"]):
            p = flat.isel(_p=i)
            row = {d: float(p[d]) for d in fit["A"].dims}
            for k in ("A", "A_err", "B", "B_err", "c", "c_err", "chi2", "dof", "birge",
                      "A_paper", "A_flux", "B_paper", "B_flux"):
                row[k] = float(p[k])
            if "dA" in fit:
                for q in ("A", "B"):
                    v, s = float(p[f"d{q}"]), float(p[f"d{q}_err"])
                    row[f"d{q}"], row[f"d{q}_err"] = v, s
                    for m in ("paper", "flux"):
                        ref = float(p[f"d{q}_{m}"])
                        row[f"d{q}_{m}"] = ref
                        row[f"z{q}_{m}"] = (v - ref) / s if s > 0 else math.nan
                    row[f"z{q}_zero"] = v / s if s > 0 else math.nan
            rows.append(row)
        diff = difference_fit(ds, corr) if "eloss_over_t" in ds.dims else {}
        res["fits"][label] = {"rows": rows, "verdicts": map_verdicts(fit),
                              "jackknife": jackknife(ds, corr),
                              "difference_route": {
                                  str(k): {q: v.get(q) for q in ("A", "A_err", "B", "B_err",
                                                                 "chi2", "dof", "error")}
                                  for k, v in diff.items()}}
    mean, err = seed_means(ds)
    ratio, pooled = seed_birge(ds)
    cores = (ds["collision_frequency"] / ds["encounter_frequency"]).mean("seed")
    per = []
    flat = mean.stack(_p=list(mean.dims))
    for i in range(flat.sizes["_p"]):
        p = {d: float(flat.isel(_p=i)[d]) for d in mean.dims}
        sel = dict(p)
        per.append({**p, "mean": float(mean.sel(sel)), "err": float(err.sel(sel)),
                    "seeds_done": int(np.isfinite(ds["h_per_encounter"].sel(sel)).sum()),
                    "block_err_mean": float(ds["h_per_encounter_error"].sel(sel).mean()),
                    "seed_birge": float(ratio.sel(sel)),
                    "cores_per_capture": float(cores.sel(sel)),
                    "theory_paper": float(ds["theory_paper_h_per_collision"].sel(sel).mean())
                    if "theory_paper_h_per_collision" in ds else math.nan,
                    "theory_flux": float(ds["theory_flux_h_per_collision"].sel(sel).mean())
                    if "theory_flux_h_per_collision" in ds else math.nan})
    res["points"] = per
    if "eloss_over_t" in ds.dims and 0.0 in ds["eloss_over_t"].values and "seed" in ds.dims:
        res["rattle_fits"] = rattle_fits(ds)
    res["seed_birge_pooled"] = pooled
    for k in ("replay_mismatch", "wall_s"):
        if k in ds:
            v = ds[k].values[np.isfinite(ds[k].values)]
            res[f"{k}_max"] = float(v.max()) if v.size else math.nan
            res[f"{k}_sum"] = float(v.sum()) if v.size else math.nan
    if "temperature_end" in ds:
        t = ds["temperature_end"].values
        res["temperature_end_range"] = [float(np.nanmin(t)), float(np.nanmax(t))]
    if "task_status" in ds:
        st = ds["task_status"].values.ravel()
        res["tasks"] = {s: int((st == s).sum()) for s in ("done", "failed", "pending")}
    return res


def _print(res):
    print(f"densities: {res['densities']}")
    if "tasks" in res:
        print(f"task points: {res['tasks']}")
    for label, f in res["fits"].items():
        print(f"\n== fit {label} ==")
        print("| E/T | A | B | c | chi2/dof | Birge | A paper / flux | B paper / flux |")
        print("|---|---|---|---|---|---|---|---|")
        for r in f["rows"]:
            c = f"{r['c']:.3f} +- {r['c_err']:.3f}" if label == "with_c" else "-"
            print(f"| {r.get('eloss_over_t', float('nan')):g} | {r['A']:.4f} +- {r['A_err']:.4f} "
                  f"| {r['B']:.4f} +- {r['B_err']:.4f} | {c} | {r['chi2']:.1f} / {r['dof']:.0f} "
                  f"| {r['birge']:.2f} | {r['A_paper']:.4f} / {r['A_flux']:.4f} "
                  f"| {r['B_paper']:.4f} / {r['B_flux']:.4f} |")
        print("\n| E/T | dA | z paper / flux / zero | dB | z paper / flux / zero |")
        print("|---|---|---|---|---|")
        for r in f["rows"]:
            if "dA" not in r or r.get("eloss_over_t") == 0.0:
                continue
            print(f"| {r['eloss_over_t']:g} | {r['dA']:.4f} +- {r['dA_err']:.4f} "
                  f"(th {r['dA_paper']:.4f} / {r['dA_flux']:.4f}) | {r['zA_paper']:+.1f} / "
                  f"{r['zA_flux']:+.1f} / {r['zA_zero']:+.1f} | {r['dB']:.4f} +- {r['dB_err']:.4f}"
                  f" (th {r['dB_paper']:.4f} / {r['dB_flux']:.4f}) | {r['zB_paper']:+.1f} / "
                  f"{r['zB_flux']:+.1f} / {r['zB_zero']:+.1f} |")
        print("\ndifference route (fit of per-density wet - dry seed means):")
        for k, v in f["difference_route"].items():
            if v.get("error"):
                print(f"  {k}: {v['error']}")
            else:
                print(f"  {k}: dA = {v['A']:.4f} +- {v['A_err']:.4f}, dB = {v['B']:.4f} +- "
                      f"{v['B_err']:.4f}, chi2/dof = {v['chi2']:.1f}/{v['dof']}")
        jk = f.get("jackknife", {})
        for q, v in jk.items():
            errs = ", ".join(f"{c:g}: {e:.4f}" for c, e in zip(v["coords"], v["err"],
                                                               strict=True))
            print(f"seed-jackknife error of {q} (E/T: err): {errs}")
        print("\nverdicts:")
        for line in f["verdicts"]:
            print("  " + line)
    print("\n| E/T | n s^2 | seeds | h/(N nu_enc) | mean block err | seed Birge | cores/capture "
          "| theory paper / flux |")
    print("|---|---|---|---|---|---|---|---|")
    for p in res["points"]:
        print(f"| {p.get('eloss_over_t', float('nan')):g} | {p['density']:g} | {p['seeds_done']} "
              f"| {p['mean']:.4f} +- {p['err']:.4f} | {p['block_err_mean']:.4f} "
              f"| {p['seed_birge']:.2f} | {p['cores_per_capture']:.1f} "
              f"| {p['theory_paper']:.4f} / {p['theory_flux']:.4f} |")
    if res.get("rattle_fits"):
        print("\nexploratory fits with g (R - 1), R = cores per capture (dA against the dry "
              "fit with c n):")
        for k, v in res["rattle_fits"].items():
            print(f"  E/T {k}: A = {v['A']:.4f} +- {v['A_err']:.4f}, dA = {v['dA']:.4f} +- "
                  f"{v['dA_err']:.4f}, g = {v['g']:.4f} +- {v['g_err']:.4f}, "
                  f"chi2/dof = {v['chi2']:.1f}/{v['dof']}")
    print(f"\npooled seed Birge factor: {res['seed_birge_pooled']:.2f}")
    for k in ("replay_mismatch_max", "wall_s_sum", "temperature_end_range"):
        if k in res:
            print(f"{k}: {res[k]}")


def synthetic(seed=7):
    """A gathered-sweep-like Dataset with known A, B, c and known Gaussian noise."""
    import xarray as xr

    rng = np.random.default_rng(seed)
    eps = np.array([0.0, 0.1, 0.3])
    dens = np.geomspace(1e-3, 0.1, 6)
    truth = {0.0: (0.5, 0.68, -0.3), 0.1: (0.53, 0.80, -0.5), 0.3: (0.62, 1.1, -1.0)}
    shape = (len(eps), len(dens), 3)
    y = np.empty(shape)
    e = np.empty(shape)
    for i, ev in enumerate(eps):
        a, b, c = truth[ev]
        mu = a * np.log(1 / dens) + b + c * dens
        s = 0.004 * (1 + 3 * ev) * np.sqrt(1 + 0.002 / dens)
        e[i] = s[:, None] * np.ones(3)
        y[i] = mu[:, None] + rng.normal(size=(len(dens), 3)) * e[i]
    coords = {"eloss_over_t": eps, "density": dens, "seed": [1, 2, 3]}
    dims = ("eloss_over_t", "density", "seed")
    th = {}
    for m, da in (("paper", 0.25), ("flux", 0.16)):
        th[f"theory_{m}_A"] = (dims, np.broadcast_to((0.5 + da * eps)[:, None, None], shape))
        th[f"theory_{m}_B"] = (dims, np.broadcast_to((-0.5 - da * eps)[:, None, None], shape))
    ds = xr.Dataset({"h_per_encounter": (dims, y), "h_per_encounter_error": (dims, e),
                     # cores per capture rising as 1/n in the wet gas; no entropy in it
                     "collision_frequency": (dims, np.broadcast_to(
                         (1.0 + 0.01 * eps[:, None, None] / dens[None, :, None]), shape)),
                     "encounter_frequency": (dims, np.ones(shape)), **th}, coords=coords)
    return ds, truth


def self_check() -> int:
    ds, truth = synthetic()
    res = report(ds)
    bad = []
    for r in res["fits"]["with_c"]["rows"]:
        a, b, c = truth[r["eloss_over_t"]]
        for name, want in (("A", a), ("B", b), ("c", c)):
            z = (r[name] - want) / r[f"{name}_err"]
            if abs(z) > 3:
                bad.append(f"E/T = {r['eloss_over_t']}: {name} = {r[name]:.4f} +- "
                           f"{r[f'{name}_err']:.4f}, true {want} ({z:+.1f} sigma)")
        if r["eloss_over_t"] > 0:
            want = truth[r["eloss_over_t"]][0] - truth[0.0][0]
            if abs(r["dA"] - want) > 3 * r["dA_err"]:
                bad.append(f"dA at E/T = {r['eloss_over_t']}: {r['dA']:.4f} vs {want}")
    for k, v in res["fits"]["with_c"]["difference_route"].items():
        e = float(k.strip("()").split(",")[0])
        want = truth[e][0] - truth[0.0][0]
        if abs(v["A"] - want) > 3 * v["A_err"]:
            bad.append(f"difference route dA at {e}: {v['A']:.4f} vs {want}")
    for k, v in res.get("rattle_fits", {}).items():
        e, label = float(k.split()[0]), k.split()[1]
        if label != "c+g":  # the g-only form lacks the data's c n: g absorbs it, by design
            continue
        if abs(v["g"]) > 3 * v["g_err"] or abs(v["A"] - truth[e][0]) > 3 * v["A_err"]:
            bad.append(f"rattle fit {k}: A = {v['A']:.4f} +- {v['A_err']:.4f}, g = "
                       f"{v['g']:.4f} +- {v['g_err']:.4f} (true A {truth[e][0]}, g 0)")
    if len(res.get("rattle_fits", {})) != 4:
        bad.append(f"rattle fits: {sorted(res.get('rattle_fits', {}))}, expected 4")
    if not 0.7 < res["seed_birge_pooled"] < 1.3:
        bad.append(f"pooled seed Birge {res['seed_birge_pooled']:.2f} for unit-variance noise")
    print(json.dumps({"self_check": "failed" if bad else "passed", "problems": bad,
                      "seed_birge_pooled": res["seed_birge_pooled"]}))
    return 1 if bad else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("nc", nargs="?", help="gathered sweep (wetgas sweep gather ... --out)")
    ap.add_argument("--figure", metavar="DIR", help="also draw the map into DIR")
    ap.add_argument("--name", default="kse_map_2d_session", help="figure file name stem")
    ap.add_argument("--min-density", type=float, default=0.0)
    ap.add_argument("--max-density", type=float, default=math.inf)
    ap.add_argument("--add", nargs="*", default=[], metavar="NC",
                    help="further gathered files (other E_loss/T, same densities and seeds)")
    ap.add_argument("--max-eloss", type=float, default=math.inf,
                    help="leave out E_loss/T above this (table and figure)")
    ap.add_argument("--json", action="store_true", help="print the numbers as JSON")
    ap.add_argument("--self-check", action="store_true")
    a = ap.parse_args(argv)
    if a.self_check:
        return self_check()
    if not a.nc:
        ap.error("a gathered .nc file (or --self-check) is required")
    import xarray as xr

    ds = xr.open_dataset(a.nc, engine="h5netcdf").load()
    for extra in a.add:  # more E_loss/T values of the same densities and seeds
        more = xr.open_dataset(extra, engine="h5netcdf").load()
        for d in ("density", "seed"):
            if not np.array_equal(ds[d].values, more[d].values):
                ap.error(f"--add {extra}: its {d} values differ from {a.nc}'s")
        ds = xr.concat([ds, more], dim="eloss_over_t", data_vars="minimal",
                       coords="minimal", compat="override", join="outer")
    if "eloss_over_t" in ds.dims:
        ds = ds.isel(eloss_over_t=np.flatnonzero(ds["eloss_over_t"].values <= a.max_eloss))
    res = report(ds, lo=a.min_density, hi=a.max_density)
    if a.json:
        print(json.dumps(res, indent=1, default=float))
    else:
        _print(res)
    if a.figure:
        from wetgas.figures.base import save
        from wetgas.figures.kse_map import kse_map

        sub = _restrict(_sorted(ds), a.min_density, a.max_density)
        for p in save(kse_map(sub), a.figure, a.name, formats=("png",)):
            print(f"wrote {p}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
