"""Covariant Lyapunov vectors against velocity space, dry and wet (issue 11, part 2).

One JSON record per (case, seed) run of :func:`wetgas.tangent.covariant.measure_covariant`
(full spectrum, N = 36 disks); ``--table FILE`` prints the tables of docs/covariant.md
from those records (two seeds: mean, error = the larger of the seed scatter / sqrt 2 and
the combined block errors).

    python benchmarks/assumptions_covariant.py [--quick] [--cases dry_0.01,...] > out.jsonl
    python benchmarks/assumptions_covariant.py --table out.jsonl
"""

from __future__ import annotations

import os

# one BLAS thread: small QRs and triangular solves, a shared 2-core machine
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from wetgas.tangent.covariant import measure_covariant  # noqa: E402

N = 36
CASES = {
    "dry_0.01": dict(density=0.01),
    "dry_0.1": dict(density=0.1),
    "dry_0.0255": dict(density=0.0255),
    "dry_0.0255_rescale": dict(density=0.0255, thermostat="rescale"),
    "wet_e0.1_0.0255": dict(density=0.0255, model="minimal", eloss=0.1, rcrit=1.1,
                            thermostat="rescale"),
}
#: exponent indices (1-based) quoted in the tables
INDICES = (1, 2, 3, 5, 10, 20, 35, 50, 69)


def _json(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, dict):
        return {k: _json(x) for k, x in v.items()}
    if isinstance(v, np.generic):
        return v.item()
    return v


def run(a):
    for name in a.cases.split(","):
        for seed in range(1, a.seeds + 1):
            w0 = time.perf_counter()
            per, back = (40, 100) if a.quick else (a.per_grain, a.backward)
            r = measure_covariant(2, N, collisions=per * N, transient=200 * N,
                                  backward=back * N, seed=seed, blocks=10, **CASES[name])
            print(json.dumps({"case": name, "wall_s": round(time.perf_counter() - w0, 1),
                              **_json(r)}), flush=True)


def _comb(recs, key, j=None):
    """Seed mean and error of recs[key] (at index j - 1)."""
    v = np.array([r[key] if j is None else r[key][j - 1] for r in recs])
    e = np.array([r[key + "_error"] if j is None else r[key + "_error"][j - 1]
                  for r in recs])
    err = math.sqrt(np.sum(e ** 2)) / len(v)
    if len(v) > 1:
        err = max(err, float(np.std(v, ddof=1)) / math.sqrt(len(v)))
    return float(v.mean()), err


def _f(x, e):
    d = max(2, 1 - int(math.floor(math.log10(e))) if e > 0 else 3)
    return f"{x:.{d}f} ± {e:.{d}f}"


def table(path):
    recs = [json.loads(line) for line in open(path) if line.strip()]
    cases = list(dict.fromkeys(r["case"] for r in recs))
    for c in cases:
        rs = [r for r in recs if r["case"] == c]
        r0 = rs[0]
        m, nu = 2 * r0["dim"] * r0["n"], r0["n_unstable"]
        print(f"\n### {c}: seeds {[r['seed'] for r in rs]}, {r0['samples']} samples each, "
              f"t_mf = {np.mean([r['mean_free_time'] for r in rs]):.3f}, "
              f"h/(N nu) = {np.mean([r['h_per_collision'] for r in rs]):.4f}, "
              f"wall {[r['wall_s'] for r in rs]} s")
        print("| j | lambda_j | cos² CLV | cos² GS | cos² CLV, conjugate j' | "
              "PR CLV | PR GS | Z_perp slope a | offset c / t_mf | R² |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        last = r0["n_clv"]
        for j in INDICES:
            jc = last + 1 - j   # the j-th slowest computed (conjugate when n_clv = 2DN)
            row = [str(j), _f(*_comb(rs, "lambda_clv", j)), _f(*_comb(rs, "cos2_clv", j)),
                   _f(*_comb(rs, "cos2_gs", j)), _f(*_comb(rs, "cos2_clv", jc)),
                   _f(*_comb(rs, "participation_clv", j)),
                   _f(*_comb(rs, "participation_gs", j)), _f(*_comb(rs, "z_slope", j)),
                   _f(*_comb(rs, "z_offset", j)), _f(*_comb(rs, "z_r2", j))]
            print("| " + " | ".join(row) + " |")
        ang, angl = _comb(rs, "min_angle_mean"), _comb(rs, "min_angle_mfp_mean")
        q = np.round([r["min_angle_q"] for r in rs], 4).tolist()
        ql = np.round([r["min_angle_mfp_q"] for r in rs], 4).tolist()
        fb = {k: [r["fraction_below"][k] for r in rs] for k in rs[0]["fraction_below"]}
        print(f"\nE^u-E^s smallest angle: mean {_f(*ang)} rad, min / 1 % / 5 % / median per "
              f"seed {q}; dq in mean free paths: mean {_f(*angl)}, {ql}, fraction below "
              f"{fb}")
        hist = np.sum([r["log10_angle_mfp_hist"]["counts"] for r in rs], axis=0)
        edges = np.round(rs[0]["log10_angle_mfp_hist"]["edges"], 2).tolist()
        print(f"log10 angle (mfp) histogram edges {edges} counts {hist.tolist()}")
        for c in sorted({c for r in rs for c in r["by_bound_pairs"]}, key=int):
            e = [r["by_bound_pairs"].get(c) for r in rs]
            e = [x for x in e if x]
            print(f"  {c} bound pairs: samples {[x['samples'] for x in e]}, median angle "
                  f"{[round(x['median_angle_mfp'], 4) for x in e]}, below 0.05: "
                  f"{[round(x['fraction_below_0.05'], 3) for x in e]}, weight of the nearest "
                  f"E^u direction on bound grains "
                  f"{[round(x['weight_on_bound_grains'], 3) for x in e]}"
                  f" (their share of grains {e[0]['bound_grain_fraction']:.3f})")
        lam = np.array(rs[0]["lambda_clv"])
        live = np.abs(lam) > 0.01 * lam[0]   # the zero-exponent block grows polynomially
        dl = np.array([np.abs(np.array(r["lambda_clv"]) - np.array(r["lambda_gs"]))
                       / np.hypot(r["lambda_clv_error"], r["lambda_gs_error"]) for r in rs])
        dz = max(float(np.max(np.abs(np.array(r["lambda_clv"]) - r["lambda_gs"])[~live]))
                 for r in rs) / lam[0]
        es = [r.get("half_backward_es_angle_max") for r in rs]
        loose = [int(np.sum(np.array(r["half_backward_misalignment_max"][:nu]) > 1e-6))
                 for r in rs]
        print(f"checks: |lambda_clv - lambda_gs| / error, |lambda| > 0.01 lambda_1: max "
              f"{dl[:, live].max():.2f}, beyond 3 sigma {int(np.sum(dl[:, live] > 3))} of "
              f"{dl[:, live].size}; zero block ({int(np.sum(~live))}): largest difference "
              f"{dz:.1e} lambda_1; E^s of a half-length backward pass: largest angle {es} "
              f"rad; CLVs j <= {nu} with misalignment > 1e-6: {loose}; largest spread "
              f"{[round(r['max_spread'], 1) for r in rs]}")
        # the paper's picture: a = 1, c = 0 for every unstable CLV; how the fit runs with j
        a = np.mean([r["z_slope"] for r in rs], axis=0)
        cc = np.mean([r["z_offset"] for r in rs], axis=0)
        r2 = np.mean([r["z_r2"] for r in rs], axis=0)
        for lo, hi in ((1, 5), (6, 20), (21, 45), (46, nu)):
            s = slice(lo - 1, hi)
            print(f"j {lo}-{hi}: a = {a[s].mean():.3f}, c/t_mf = {cc[s].mean():.3f}, "
                  f"R² = {r2[s].mean():.3f}, PR = "
                  f"{np.mean([r['participation_clv'][s] for r in rs]):.3f}, cos² = "
                  f"{np.mean([r['cos2_clv'][s] for r in rs]):.4f}, GS cos² = "
                  f"{np.mean([r['cos2_gs'][s] for r in rs]):.4f}")
        print(f"(2 D N = {m}, E^u dimension {nu})")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="short runs")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--per-grain", type=int, default=500,
                    help="sampled collisions per grain (a sample every N)")
    ap.add_argument("--backward", type=int, default=400,
                    help="backward transient, collisions per grain")
    ap.add_argument("--table", help="summarise a JSONL file of records instead")
    a = ap.parse_args()
    if a.table:
        table(a.table)
    else:
        run(a)


if __name__ == "__main__":
    main()
