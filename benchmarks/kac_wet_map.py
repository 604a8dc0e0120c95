"""The wet Kac process against a measured KSE map (issue 16, goal 3).

For each (E_loss/T, n sigma^D) point of a gathered map (default
``docs/data/kse_map_2d_session.nc``: EDMD, D = 2, N = 100, r_crit = 1.1 sigma, rescaling
thermostat; or a gathered store of ``sweeps/kse_map_2d.toml`` / ``kse_map_3d.toml`` with
``--map FILE --rcrit R``), run the wet Kac process -- exact square-well cycles between
uncorrelated partners, with or without the bridge partners' shadow -- and print its
h/(N nu_enc) beside the measured one (mean and standard error of the finished seeds).
Both carry their rescaling thermostat's term (about E_loss/2T per encounter), so the raw
values are compared.

    python benchmarks/kac_wet_map.py --eps 0.03,0.1 --densities 0.001,0.00631,0.03981 \
        [--map FILE --dim 3 --rcrit 1.05] [--no-shielding] [--clusters compact] [--n 36] \
        [--seeds 2] [--collisions-per-grain 1500] > out.jsonl
    python benchmarks/kac_wet_map.py --table out.jsonl [dry.jsonl ...] [--clusters compact]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from wetgas.analysis.kac_wet import kac_wet_lyapunov

MAP = Path(__file__).resolve().parents[1] / "docs" / "data" / "kse_map_2d_session.nc"


def measured(path, eps: float, density: float, rcrit: float):
    """Seed mean, its standard error and collisions per capture of the finished tasks."""
    import xarray as xr

    with xr.open_dataset(path) as raw:
        ds = raw.sortby("eloss_over_t")
        at = {"eloss_over_t": eps, "density": density}
        if "rcrit" in ds.dims:
            at["rcrit"] = rcrit
        elif abs(float(ds.rcrit.max()) - rcrit) > 1e-9:
            raise SystemExit(f"{path} holds r_crit = {float(ds.rcrit.max())}, not {rcrit}")
        pick = ds.sel(at, method="nearest")
        h = pick.h_per_encounter.values
        ok = np.isfinite(h)
        if not ok.any():
            return None
        cpc = (pick.collision_frequency / pick.encounter_frequency).values[ok]
        h = h[ok]
    err = float(h.std(ddof=1) / math.sqrt(h.size)) if h.size > 1 else float("nan")
    return float(h.mean()), err, float(np.mean(cpc)), int(h.size)


def run(a):
    eps = [float(x) for x in a.eps.split(",")]
    dens = [float(x) for x in a.densities.split(",")]
    for e in eps:
        for x in dens:
            got = measured(a.map, e, x, a.rcrit)
            if got is None:
                continue  # not measured yet
            hm, hm_err, cores, nseeds = got
            rows = []
            for seed in range(1, a.seeds + 1):
                t0 = time.perf_counter()
                r = kac_wet_lyapunov(a.dim, a.n, x, e, a.rcrit,
                                     collisions=a.collisions_per_grain * a.n,
                                     seed=seed, shielding=a.shielding, repeat_pairs=False,
                                     clusters=a.clusters)
                rows.append((r.h_enc, r.h_enc_error, r.cores_per_capture,
                             time.perf_counter() - t0))
            h = np.array([q[0] for q in rows])
            err = math.sqrt(sum(q[1] ** 2 for q in rows)) / len(rows)
            print(json.dumps({
                "dim": a.dim, "rcrit": a.rcrit, "eps": e, "density": x, "n": a.n,
                "seeds": a.seeds, "edmd_seeds": nseeds,
                "shielding": a.shielding, "repeat_pairs": False, "clusters": a.clusters,
                "collisions": a.collisions_per_grain * a.n,
                "kac_h_enc": float(h.mean()), "kac_h_enc_error": err,
                "kac_seed_values": h.tolist(),
                "kac_collisions_per_capture": 1.0 + float(np.mean([q[2] for q in rows])),
                "edmd_h_enc": hm, "edmd_h_enc_error": hm_err,
                "edmd_collisions_per_capture": cores,
                "wall_s": float(sum(q[3] for q in rows))}), flush=True)


def _rows(paths, clusters="tree"):
    """The shadowed process' rows of ``paths`` with the clusters' geometry ``clusters``
    (rows without the key are 'tree'); of the same point (D, r_crit, E/T, density) the
    longest run (dry rows pair with wet ones of the same length)."""
    rows = [json.loads(line) for p in paths for line in Path(p).read_text().splitlines()]
    rows = [r for r in rows if r.get("shielding", True)
            and r.get("clusters", "tree") == clusters]
    wet = {}
    for r in rows:
        if r["eps"] > 0:
            k = (r.get("dim", 2), r.get("rcrit", 1.1), r["eps"], r["density"])
            if k not in wet or r["collisions"] > wet[k]["collisions"]:
                wet[k] = r
    return [r for r in rows if r["eps"] == 0] + list(wet.values())


def _with_dry(paths, clusters="tree"):
    """The wet rows of ``paths`` that have their dry process in ``paths`` (same D, density,
    N, run length), each with the prediction of ``theory kse --stretching kinetic``."""
    from wetgas.theory.dry_reference import dry_reference

    rows = _rows(paths, clusters)
    dry = {(r.get("dim", 2), r["density"], r["n"], r["collisions"]): r
           for r in rows if r["eps"] == 0}
    out = []
    for r in rows:
        d = dry.get((r.get("dim", 2), r["density"], r["n"], r["collisions"]))
        if r["eps"] == 0 or d is None:
            continue
        ref, ref_err = dry_reference(r.get("dim", 2), r["density"])
        out.append({**r, "prediction": ref + r["kac_h_enc"] - d["kac_h_enc"],
                    "prediction_error": math.sqrt(ref_err ** 2 + r["kac_h_enc_error"] ** 2
                                                  + d["kac_h_enc_error"] ** 2)})
    return out


def figure(paths, out: Path, clusters="tree"):
    """Store the figure's data (``out``.json) and draw it (``out``.png/.pdf), from the rows
    with the clusters' geometry ``clusters``."""
    from wetgas.analysis.kac_lyapunov import kac_lyapunov
    from wetgas.cli.main import KAC_DENSITY
    from wetgas.figures.base import save
    from wetgas.figures.prediction import kinetic_prediction
    from wetgas.io.atomic import atomic_write
    from wetgas.theory.kse import h_per_collision, kse_coefficients

    pred = _with_dry(paths, clusters)
    b_kac = {}  # the Kac process' dry B against the flux measure's (theory kse --stretching kac)
    for dim in sorted({r.get("dim", 2) for r in pred}):
        kac = kac_lyapunov(dim, 36, KAC_DENSITY, collisions=1500 * 36, seed=1,
                           repeat_pairs=False)
        b_kac[dim] = kac.b_estimate - float(kse_coefficients(dim, 0.0, 1.1).B)
    rows = []
    for r in pred:
        th = {f"theory_{c}": float(h_per_collision(r.get("dim", 2), r["eps"],
                                                   r.get("rcrit", 1.1), r["density"],
                                                   model="squarewell", convention=c))
              + r["eps"] / 2.0 for c in ("best", "paper")}
        th["theory_kac"] = th["theory_best"] + b_kac[r.get("dim", 2)]
        rows.append({"dim": r.get("dim", 2), "rcrit": r.get("rcrit", 1.1), "eps": r["eps"],
                     "density": r["density"], "edmd": r["edmd_h_enc"],
                     "edmd_error": r["edmd_h_enc_error"], "prediction": r["prediction"],
                     "prediction_error": r["prediction_error"], **th})
    data = {"rows": rows, "params": {
        "measured": "EDMD lyapunov maps, N = 100, rescaling thermostat, seed means "
                    "(docs/data/kse_map_2d_session.nc and the stores of "
                    "sweeps/kse_map_2d.toml, kse_map_3d.toml)",
        "kinetic_n": "/".join(str(n) for n in sorted({r["n"] for r in pred})),
        "kinetic_clusters": clusters,
        "kac_dry_B_shift": b_kac,
        "kinetic_collisions": "1500 N collisions (15000 N at the longest)",
        "kinetic_seeds": "1, 2"},
        "what": "theory kse --stretching kinetic against the measured KSE maps: each row "
                "one (D, r_crit, E/T, n sigma^D); theory_* are the analytic h_per_collision "
                "plus E/2T, the rescaling thermostat's term (theory_kac: the flux measure "
                "with the Kac process' dry B, kac_dry_B_shift added)"}
    with atomic_write(out.with_suffix(".json")) as fh:
        fh.write((json.dumps(data, indent=1) + "\n").encode())
    save(kinetic_prediction(data), out.parent, out.name)


def table(paths, clusters="tree"):
    """The comparison table of one or more output files.  Where the same files hold the
    dry process (E/T = 0) at the point's D, density, N and run length, the prediction of
    ``theory kse --stretching kinetic`` follows too: the simulations' dry gas plus the
    process' wet - dry increment."""
    from wetgas.theory.dry_reference import dry_reference

    rows = _rows(paths, clusters)
    dry = {(r.get("dim", 2), r["density"], r["n"], r["collisions"]): r
           for r in rows if r["eps"] == 0}
    print("| D | r_crit | E/T | nσ^D | wet Kac | kinetic prediction (dry reference + "
          "increment) | EDMD map, N = 100 | Kac/EDMD − 1 | prediction/EDMD − 1 | "
          "collisions per capture, Kac / EDMD |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if r["eps"] == 0:
            continue
        m, me = r["edmd_h_enc"], r["edmd_h_enc_error"]
        rel = r["kac_h_enc"] / m - 1.0
        rel_err = math.hypot(r["kac_h_enc_error"] / m, r["kac_h_enc"] * me / m ** 2)
        d = dry.get((r.get("dim", 2), r["density"], r["n"], r["collisions"]))
        pred = pred_s = "—"
        if d is not None:
            ref, ref_err = dry_reference(r.get("dim", 2), r["density"])
            p = ref + r["kac_h_enc"] - d["kac_h_enc"]
            pe = math.sqrt(ref_err ** 2 + r["kac_h_enc_error"] ** 2 + d["kac_h_enc_error"] ** 2)
            pred = f"{p:.3f} ± {pe:.3f}"
            pred_s = f"{100 * (p / m - 1):+.1f} ± {100 * math.hypot(pe / m, p * me / m ** 2):.1f} %"
        print(f"| {r.get('dim', 2)} | {r.get('rcrit', 1.1):g} | {r['eps']:g} | "
              f"{r['density']:g} | {r['kac_h_enc']:.3f} ± {r['kac_h_enc_error']:.3f} | "
              f"{pred} | {m:.3f} ± {me:.3f} | {100 * rel:+.1f} ± {100 * rel_err:.1f} % | "
              f"{pred_s} | {r['kac_collisions_per_capture']:.2f} / "
              f"{r['edmd_collisions_per_capture']:.2f} |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--eps", default="0.03,0.1")
    ap.add_argument("--densities", default="0.001,0.00631,0.03981")
    ap.add_argument("--map", type=Path, default=MAP, help="a gathered map (netCDF)")
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--rcrit", type=float, default=1.1)
    ap.add_argument("--n", type=int, default=36)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--collisions-per-grain", type=int, default=1500)
    ap.add_argument("--no-shielding", dest="shielding", action="store_false")
    ap.add_argument("--clusters", choices=("tree", "compact"), default="tree",
                    help="the clusters' geometry (kac_wet_lyapunov); with --table: "
                    "which rows to show")
    ap.add_argument("--table", metavar="FILE", nargs="+")
    ap.add_argument("--figure", metavar="OUT", type=Path,
                    help="with --table's files: store OUT.json and draw OUT.png/.pdf")
    a = ap.parse_args(argv)
    if a.table and a.figure:
        figure(a.table, a.figure, a.clusters)
    elif a.table:
        table(a.table, a.clusters)
    else:
        run(a)


if __name__ == "__main__":
    main()
