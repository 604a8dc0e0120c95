"""The wet gas cycle by cycle: measured velocity-space growth against the theory's
ln|det M| of each collision cycle, and the wet B chain (issue 11, parts 2 and 3).

Run (one JSON line per (case, density, seed), the per-cycle arrays to DIR/*.npz):

    python benchmarks/assumptions_wet_cycles.py run --out DIR [--cases wet2_e0.1,...]
        [--per-grain 1000] [--seeds 1,2]

Report (seeds combined; the chain against ``theory kse`` on the paper's ensemble):

    python benchmarks/assumptions_wet_cycles.py report DIR

docs/assumptions.md quotes both.
"""

from __future__ import annotations

import os

# one BLAS thread: the tangent QRs are small, threads on a shared 2-core machine hurt
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import glob  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from wetgas.analysis.ensemble import jackknife  # noqa: E402

CASES = {
    "wet2_e0.1": dict(dim=2, n=36, eloss=0.1, densities=[0.0255, 0.0637]),
    "wet2_e0.01": dict(dim=2, n=36, eloss=0.01, densities=[0.0255, 0.0637]),
    "wet2_e0.1_n64": dict(dim=2, n=64, eloss=0.1, densities=[0.0637]),
    "wet3_e0.1": dict(dim=3, n=27, eloss=0.1, densities=[0.03]),
    "wet3_e0.01": dict(dim=3, n=27, eloss=0.01, densities=[0.03]),
}
RCRIT = 1.1


def run(a):
    from wetgas.analysis.manifold import measure_manifold

    os.makedirs(a.out, exist_ok=True)
    for name in a.cases.split(","):
        case = dict(CASES[name])
        dens = case.pop("densities")
        for x in dens:
            for seed in (int(s) for s in a.seeds.split(",")):
                tag = f"{name}_n{x}_s{seed}"
                if os.path.exists(os.path.join(a.out, tag + ".json")):
                    continue  # done in an earlier call
                w0 = time.perf_counter()
                r = measure_manifold(density=x, model="minimal", rcrit=RCRIT,
                                     thermostat="rescale", per_collision=True,
                                     collisions=a.per_grain * case["n"],
                                     transient=100 * case["n"], seed=seed,
                                     keep_cycles=True, **case)
                table = r.pop("cycle_table")
                np.savez_compressed(os.path.join(a.out, tag + ".npz"), **table)
                rec = {"case": name, "tag": tag, "wall_s": round(time.perf_counter() - w0, 1),
                       **r}
                with open(os.path.join(a.out, tag + ".json"), "w") as f:
                    json.dump(rec, f, default=float)
                print(json.dumps({k: rec[k] for k in ("tag", "wall_s", "h_per_encounter")}),
                      flush=True)


# -- report --------------------------------------------------------------------------------
def combine(values):
    """Inverse-variance mean of (value, error) pairs, error scaled by the Birge factor."""
    v = np.array([p[0] for p in values], dtype=float)
    e = np.array([p[1] for p in values], dtype=float)
    ok = np.isfinite(v) & np.isfinite(e) & (e > 0)
    if not ok.any():
        return math.nan, math.nan
    v, e = v[ok], e[ok]
    w = 1.0 / e**2
    m = float(np.sum(w * v) / np.sum(w))
    err = math.sqrt(1.0 / np.sum(w))
    if len(v) > 1:
        birge = math.sqrt(max(1.0, float(np.sum(w * (v - m) ** 2)) / (len(v) - 1)))
        err *= birge
    return m, err


def half(p):
    """h/(N nu_enc) = half the mean ln-growth per cycle."""
    return p[0] / 2, p[1] / 2


def _enc_error(r):
    # runs before measure_manifold returned it: the per-collision error, rescaled
    e = r.get("h_per_encounter_error", math.nan)
    if not math.isfinite(e):
        e = r["h_per_collision_error"] * r["h_per_encounter"] / r["h_per_collision"]
    return e


def bound_regression(paths, blocks=10):
    """Fit of a bound cycle's measured growth on ln x_i, ln v_i, ln t_3 (the theory's
    ln(x_i v_i t_3) has coefficients 1, 1, 1), per seed with time-block jackknife errors,
    seeds combined."""
    per = []
    for path in paths:
        t = np.load(path)
        b = ((t["class_bound_free"] | t["class_bridged_bound"]) & (t["t_cycle"] > 0)
             & np.isfinite(t["theory_leading"]))
        X = np.column_stack([np.ones(b.sum()), np.log(t["x_i"][b]), np.log(t["v_rel"][b]),
                             np.log(t["t_cycle"][b])])
        y, tm = t["measured"][b], t["time"][b]
        edges = np.linspace(tm.min(), tm.max() + 1e-9, blocks + 1)
        blk = np.clip(np.searchsorted(edges, tm, side="right") - 1, 0, blocks - 1)
        full = np.linalg.lstsq(X, y, rcond=None)[0]
        loo = np.array([np.linalg.lstsq(X[blk != k], y[blk != k], rcond=None)[0]
                        for k in range(blocks)])
        err = np.sqrt((blocks - 1) / blocks * np.sum((loo - loo.mean(0)) ** 2, axis=0))
        per.append((full, err))
    return [combine([(f[i], e[i]) for f, e in per]) for i in range(4)]


def _classes(c):
    out = {}
    for cl in CLASSES:
        cc = [ci[cl] for ci in c if cl in ci]
        if not cc:
            continue
        d = {"count": sum(k["count"] for k in cc),
             "fraction": float(np.mean([k["fraction"] for k in cc])),
             "theory_bound_fraction": float(np.mean([k["theory_bound_fraction"] for k in cc]))}
        for key in ("mean_measured", "mean_leading", "mean_gap_leading", "share_gap_leading",
                    "slope_leading", "mean_exact", "mean_gap_exact",
                    "mean_gap_leading_t3_theory", "share_gap_leading_t3_theory"):
            d[key] = combine([k[key] for k in cc if key in k])
        out[cl] = d
    return out


def ensemble_checks(paths, blocks=10):
    """Per seed, time-block jackknife, seeds combined: the measured ln t_3 of bound cycles
    minus the theory's <ln t_3 | V> (kinetic rate), and the binding probability of free
    captures (engine) and of their (b, w) under the binary orbit (theory's rule)."""
    res = {"ln_t3_minus_theory": [], "bind_free": [], "bind_free_theory_rule": []}
    for path in paths:
        t = np.load(path)
        closed = t["class_scatter_free"] | t["class_bound_free"]
        tb = (t["class_bound_free"] | t["class_bridged_bound"]) & t["theory_bound"] & (
            t["t_cycle"] > 0)
        d = t["theory_leading"] - t["theory_leading_t3_theory"]
        tm = t["time"]
        edges = np.linspace(tm.min(), tm.max() + 1e-9, blocks + 1)
        blk = np.clip(np.searchsorted(edges, tm, side="right") - 1, 0, blocks - 1)

        def jk(sel, y, blk=blk):
            return jackknife(lambda a, c: a / c, [np.bincount(blk[sel], y[sel], blocks),
                                                  np.bincount(blk[sel], None, blocks)
                                                  .astype(float)])

        res["ln_t3_minus_theory"].append(jk(tb, d))
        res["bind_free"].append(jk(closed, t["class_bound_free"].astype(float)))
        res["bind_free_theory_rule"].append(jk(closed, t["theory_bound"].astype(float)))
    return {k: combine(v) for k, v in res.items()}


def fmt(p, digits=3):
    return f"{p[0]:.{digits}f} ± {p[1]:.{digits}f}"


CLASSES = ("scatter_free", "bound_free", "bridged_scatter", "bridged_bound", "after_bound")


def report(a):
    from wetgas.theory.kse import h_per_collision, kse_coefficients

    groups = {}
    for path in sorted(glob.glob(os.path.join(a.dir, "*.json"))):
        with open(path) as f:
            r = json.load(f)
        groups.setdefault((r["case"], r["density"]), []).append(r)
    rows = {}
    for (case, x), runs in sorted(groups.items()):
        D, eloss = runs[0]["dim"], runs[0]["eloss"]
        c = [r["cycles"] for r in runs]
        out = {"seeds": len(runs), "cycles": sum(ci["cycles"] for ci in c)}
        out["h_meas_raw"] = combine([(r["h_per_encounter"], _enc_error(r)) for r in runs])
        out["h_meas"] = half(combine([ci["mean_measured"] for ci in c]))
        out["kick_term"] = float(np.mean([ci["kick_check"]["mean_kick_term"] for ci in c]))
        out["kick_minus_other"] = combine([(ci["kick_check"]["kick_minus_other"],
                                            ci["kick_check"]["kick_minus_other_error"])
                                           for ci in c])
        for f in ("leading", "exact", "leading_t3_theory"):
            out[f"h_{f}"] = half(combine([ci[f"mean_{f}"] for ci in c]))
            out[f"gap_{f}"] = half(combine([ci[f"mean_gap_{f}"] for ci in c]))
        out["gap_by_piece"] = combine([ci["by_piece"]["mean_gap_leading"] for ci in c])
        for conv in ("best", "paper"):
            out[f"h_theory_{conv}"] = float(h_per_collision(D, eloss, RCRIT, x, "squarewell",
                                                            convention=conv))
        paths = [os.path.join(a.dir, r["tag"] + ".npz") for r in runs]
        out["bound_fit"] = dict(zip(("const", "ln_x", "ln_v", "ln_t3"),
                                    bound_regression(paths), strict=True))
        out["ensemble_checks"] = ensemble_checks(paths)
        out["p_bound_theory"] = float(kse_coefficients(D, eloss, RCRIT, "squarewell",
                                                       include_b=False).P_bound)
        out["classes"] = _classes(c)
        out["classes_by_piece"] = _classes([ci["by_piece"] for ci in c])
        ev = [ci["event_terms"] for ci in c]
        out["event_terms"] = {name: combine([(e["mean_growth"][q], e["mean_growth_error"][q])
                                             for e in ev])
                              for q, name in enumerate(ev[0]["kinds"])}
        out["event_counts"] = np.sum([e["events"] for e in ev], axis=0).tolist()
        out["foreign_fraction"] = float(np.mean([e["foreign_fraction"] for e in ev]))
        # the theory on the free captures alone (no captures on bridged grains)
        cl = out["classes"]
        fr = [cl[k]["fraction"] for k in ("scatter_free", "bound_free") if k in cl]
        mv = [cl[k]["mean_leading"] for k in ("scatter_free", "bound_free") if k in cl]
        out["h_leading_free"] = (sum(f * v[0] for f, v in zip(fr, mv, strict=True)) / sum(fr)
                                 / 2, math.sqrt(sum((f * v[1]) ** 2 for f, v in
                                                    zip(fr, mv, strict=True))) / sum(fr) / 2)
        gs = cl["scatter_free"]["mean_gap_leading"][0]
        for d in cl.values():  # the class's gap beyond that of a free scattering cycle
            d["excess_share"] = (d["share_gap_leading"][0] - d["fraction"] * gs,
                                 d["share_gap_leading"][1])
        rows[f"{case} n={x}"] = out
    print(json.dumps(rows, indent=1, default=float))
    print()
    print("| gas | cycles | theory (best, paper) | theory on measured cycles | measured "
          "(kick removed) | measured h/(N nu_enc) | kick term per kick, check |")
    print("|---|---|---|---|---|---|---|")
    for k, o in rows.items():
        print(f"| {k} | {o['cycles']} | {o['h_theory_best']:.3f}, {o['h_theory_paper']:.3f} |"
              f" {fmt(o['h_leading'])} | {fmt(o['h_meas'])} | {fmt(o['h_meas_raw'])} | "
              f"{o['kick_term']:.3f}, {fmt(o['kick_minus_other'])} |")
    print()
    print("| gas | bound cycles: const | ln x_i | ln v_i | ln t_3 |")
    print("|---|---|---|---|---|")
    for k, o in rows.items():
        f = o["bound_fit"]
        print(f"| {k} | {fmt(f['const'], 2)} | {fmt(f['ln_x'], 2)} | {fmt(f['ln_v'], 2)} | "
              f"{fmt(f['ln_t3'], 2)} |")
    print()
    kinds = next(iter(rows.values()))["event_terms"].keys()
    print("| gas | " + " | ".join(f"{q}: events, growth each" for q in kinds)
          + " | outside their cycle |")
    print("|---|" + "---|" * (len(kinds) + 1))
    for k, o in rows.items():
        e = o["event_terms"]
        print(f"| {k} | " + " | ".join(f"{n}, {fmt(e[q], 3)}" for n, q in
                                       zip(o["event_counts"], kinds, strict=True))
              + f" | {o['foreign_fraction']:.2f} |")
    print()
    print("| gas | ln t_3 - theory's <ln t_3 / V> (bound cycles) | bind, free captures | "
          "their (b, w) bound by the binary orbit | P_bound (theory, flux) |")
    print("|---|---|---|---|---|")
    for k, o in rows.items():
        e = o["ensemble_checks"]
        print(f"| {k} | {fmt(e['ln_t3_minus_theory'])} | {fmt(e['bind_free'], 4)} | "
              f"{fmt(e['bind_free_theory_rule'], 4)} | {o['p_bound_theory']:.4f} |")
    print()
    print("| gas | theory, free captures only | with the theory's t_3 law | gap | gap by piece |")
    print("|---|---|---|---|---|")
    for k, o in rows.items():
        print(f"| {k} | {fmt(o['h_leading_free'])} | {fmt(o['h_leading_t3_theory'])} | "
              f"{fmt(o['gap_leading'])} | {fmt(half(o['gap_by_piece']))} |")
    print()
    print("| gas | class | fraction | theory binds | measured | theory (DetM) | gap | gap (exact)"
          " | slope | share of the gap | beyond a scattering cycle | gap by piece |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for k, o in rows.items():
        for cl, d in o["classes"].items():
            print(f"| {k} | {cl} | {d['fraction']:.3f} | {d['theory_bound_fraction']:.2f} | "
                  f"{fmt(d['mean_measured'], 2)} | {fmt(d['mean_leading'], 2)} | "
                  f"{fmt(d['mean_gap_leading'], 2)} | {fmt(d['mean_gap_exact'], 2)} | "
                  f"{fmt(d['slope_leading'], 2)} | {fmt(d['share_gap_leading'], 3)} | "
                  f"{fmt(d['excess_share'], 3)} | "
                  f"{fmt(o['classes_by_piece'][cl]['mean_gap_leading'], 2)} |")
    _differences(rows)


def _differences(rows):
    """E_loss/T = 0.1 minus 0.01 at each density: the wet excess, step by step."""
    keys = ("h_theory_paper", "h_theory_best", "h_leading", "h_meas", "h_meas_raw")
    print()
    print("| D, n | " + " | ".join(keys) + " | (i) ensemble | (ii) cycles | thermostat |")
    print("|---|" + "---|" * (len(keys) + 3))
    for k, o in rows.items():
        if "e0.1 " not in k:
            continue
        lo = rows.get(k.replace("e0.1 ", "e0.01 "))
        if lo is None:
            continue

        def d(key, o=o, lo=lo):
            a, b = o[key], lo[key]
            if isinstance(a, float):
                return a - b, 0.0
            return a[0] - b[0], math.hypot(a[1], b[1])

        dd = {q: d(q) for q in keys}
        ens = (dd["h_leading"][0] - dd["h_theory_best"][0], dd["h_leading"][1])
        cyc = (dd["h_meas"][0] - dd["h_leading"][0], math.hypot(dd["h_meas"][1],
                                                                dd["h_leading"][1]))
        th = (dd["h_meas_raw"][0] - dd["h_meas"][0], math.hypot(dd["h_meas_raw"][1],
                                                                dd["h_meas"][1]))
        print(f"| {k.replace('wet', '').replace('_e0.1', '')} | "
              + " | ".join(fmt(dd[q]) for q in keys)
              + f" | {fmt(ens)} | {fmt(cyc)} | {fmt(th)} |")
        print("|   excess shares by class (half, per N nu), 0.1 minus 0.01: " + ", ".join(
            f"{c}: {fmt(half(_dx(o, lo, c)))}" for c in o["classes"]) + " |")


def _dx(o, lo, c):
    a = o["classes"][c]["excess_share"]
    b = lo["classes"].get(c, {}).get("excess_share", (0.0, 0.0))
    return a[0] - b[0], math.hypot(a[1], b[1])


def main():
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--out", required=True)
    r.add_argument("--cases", default="wet2_e0.1,wet2_e0.01")
    r.add_argument("--per-grain", type=int, default=1000,
                   help="sampled collisions per grain (transient: 100 per grain)")
    r.add_argument("--seeds", default="1,2")
    p = sub.add_parser("report")
    p.add_argument("dir")
    a = ap.parse_args()
    run(a) if a.cmd == "run" else report(a)


if __name__ == "__main__":
    main()
