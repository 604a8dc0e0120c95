"""Covariant Lyapunov vectors against velocity space, dry and wet (issue 11, part 2).

One JSON record per (case, seed) run of :func:`wetgas.tangent.covariant.measure_covariant`
(full spectrum, N = 36 disks unless ``--n``); ``--table FILE`` prints the tables of
docs/covariant.md from those records (two seeds: mean, error = the larger of the seed
scatter / sqrt 2 and the combined block errors).

    python benchmarks/assumptions_covariant.py [--quick] [--cases dry_0.01,...] > out.jsonl
    python benchmarks/assumptions_covariant.py --table out.jsonl
    python benchmarks/assumptions_covariant.py --cases wet_e0.01_0.0255,wet_e0.5_0.0255
    python benchmarks/assumptions_covariant.py --n 64 --per-grain 200 --backward 200 \
        --cases dry_0.0255,wet_e0.1_0.0255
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
    # not in the default set: the binding strength, and N
    "wet_e0.01_0.0255": dict(density=0.0255, model="minimal", eloss=0.01, rcrit=1.1,
                             thermostat="rescale"),
    "wet_e0.5_0.0255": dict(density=0.0255, model="minimal", eloss=0.5, rcrit=1.1,
                            thermostat="rescale"),
}
DEFAULT = ("dry_0.01", "dry_0.1", "dry_0.0255", "dry_0.0255_rescale", "wet_e0.1_0.0255")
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
            n = a.n
            r = measure_covariant(2, n, collisions=per * n, transient=200 * n,
                                  backward=back * n, seed=seed, blocks=10, **CASES[name])
            label = name if n == N else f"{name}_N{n}"
            print(json.dumps({"case": label, "wall_s": round(time.perf_counter() - w0, 1),
                              **_json(r)}), flush=True)


def _comb(recs, key, j=None, group=None):
    """Seed mean and error of recs[key] (at index j - 1, or averaged over the 1-based
    index range ``group``): the larger of the seed scatter / sqrt(seeds) and the
    combined block errors (correlations between indices ignored)."""
    def pick(r, k):
        x = np.asarray(r[k], dtype=float)
        if j is not None:
            return x[j - 1]
        if group is not None:
            lo, hi = group
            return x[lo - 1:hi].mean() if k == key else math.sqrt(
                np.sum(x[lo - 1:hi] ** 2)) / (hi - lo + 1)
        return x
    v = np.array([pick(r, key) for r in recs])
    e = np.array([pick(r, key + "_error") for r in recs])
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
    by = {c: [r for r in recs if r["case"] == c] for c in cases}
    print("Runs: case, seeds, samples per seed, t_mf, h/(N nu) (all cores), wall s per seed")
    for c, rs in by.items():
        print(f"- {c}: {[r['seed'] for r in rs]}, {rs[0]['samples']}, "
              f"{np.mean([r['mean_free_time'] for r in rs]):.3f}, "
              f"{np.mean([r['h_per_collision'] for r in rs]):.4f}, {[r['wall_s'] for r in rs]}")

    def groups(nu):
        """Index ranges 1-5, 6-20, 21-45, 46-69 at N = 36, in proportion at other N."""
        e = [0] + [round(f * nu) for f in (5 / 69, 20 / 69, 45 / 69)] + [nu]
        return [(e[i] + 1, e[i + 1]) for i in range(4)]

    print("\n| case | j | cos² CLV | cos² GS | PR CLV | PR GS | a | c / t_mf | R² |")
    print("|---|---|---|---|---|---|---|---|---|")
    for c, rs in by.items():
        for g in groups(rs[0]["n_unstable"]):
            row = [c, f"{g[0]}-{g[1]}"] + [_f(*_comb(rs, k, group=g)) for k in (
                "cos2_clv", "cos2_gs", "participation_clv", "participation_gs", "z_slope",
                "z_offset", "z_r2")]
            print("| " + " | ".join(row) + " |")
    print("\nPer index (dry_0.0255 and wet only):")
    for c in [c for c in cases if c in ("dry_0.0255", "wet_e0.1_0.0255")]:
        rs = by[c]
        last = rs[0]["n_clv"]
        print(f"\n{c}\n\n| j | lambda_j | cos² CLV | cos² GS | cos² CLV j' | cos² mid j | "
              f"cos² mid j' | PR CLV | PR CLV j' | a | c / t_mf | R² |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for j in INDICES:
            jc = last + 1 - j   # the j-th slowest computed (conjugate when n_clv = 2DN)
            row = [str(j)] + [_f(*_comb(rs, k, jj)) for k, jj in (
                ("lambda_clv", j), ("cos2_clv", j), ("cos2_gs", j), ("cos2_clv", jc),
                ("cos2_clv_mid", j), ("cos2_clv_mid", jc), ("participation_clv", j),
                ("participation_clv", jc), ("z_slope", j), ("z_offset", j), ("z_r2", j))]
            print("| " + " | ".join(row) + " |")
    print("\n| case | mean angle (rad) | mean, dq in mfp | 1 % quantile (mfp), per seed | "
          "fraction < 0.05 (mfp) | fraction < 0.1 (mfp) | minimum (mfp) |")
    print("|---|---|---|---|---|---|---|")
    for c, rs in by.items():
        q = [round(r["min_angle_mfp_q"][1], 4) for r in rs]
        f5 = [round(r["fraction_below"]["0.05"], 3) for r in rs]
        f1 = [round(r["fraction_below"]["0.1"], 3) for r in rs]
        mn = min(r["min_angle_mfp_q"][0] for r in rs)
        print(f"| {c} | {_f(*_comb(rs, 'min_angle_mean'))} | "
              f"{_f(*_comb(rs, 'min_angle_mfp_mean'))} | {q} | {f5} | {f1} | {mn:.1e} |")
    for c, rs in by.items():
        counts = sorted({k for r in rs for k in r["by_bound_pairs"]}, key=int)
        if counts == ["0"]:
            continue
        print(f"\n{c}: by bound pairs at the sample (per seed)\n\n| bound pairs | samples | "
              f"median angle (mfp) | fraction < 0.05 | weight of the nearest E^u direction "
              f"on bound grains | their share of grains |\n|---|---|---|---|---|---|")
        for k in counts:
            e = [r["by_bound_pairs"][k] for r in rs if k in r["by_bound_pairs"]]
            print(f"| {k} | {[x['samples'] for x in e]} | "
                  f"{[round(x['median_angle_mfp'], 4) for x in e]} | "
                  f"{[round(x['fraction_below_0.05'], 3) for x in e]} | "
                  f"{[round(x['weight_on_bound_grains'], 3) for x in e]} | "
                  f"{np.mean([x['bound_grain_fraction'] for x in e]):.3f} |")
    print("\nChecks per case:")
    for c, rs in by.items():
        nu = rs[0]["n_unstable"]
        lam = np.array(rs[0]["lambda_clv"])
        live = np.abs(lam) > 0.01 * lam[0]   # the zero-exponent block grows polynomially
        dl = np.array([np.abs(np.array(r["lambda_clv"]) - np.array(r["lambda_gs"]))
                       / np.hypot(r["lambda_clv_error"], r["lambda_gs_error"]) for r in rs])
        dz = max(float(np.max(np.abs(np.array(r["lambda_clv"]) - r["lambda_gs"])[~live]))
                 for r in rs) / lam[0]
        es = max(r.get("half_backward_es_angle_max") or 0.0 for r in rs)
        loose = [int(np.sum(np.array(r["half_backward_misalignment_max"][:nu]) > 1e-2))
                 for r in rs]
        print(f"- {c}: |lambda_clv - lambda_gs| / error (|lambda| > 0.01 lambda_1): max "
              f"{dl[:, live].max():.2f}, {int(np.sum(dl[:, live] > 3))} of "
              f"{dl[:, live].size} beyond 3; zero block ({int(np.sum(~live))}): largest "
              f"difference {dz:.1e} lambda_1; E^s from a half-length backward pass: largest "
              f"angle {es:.1e} rad; unstable CLVs whose half-pass direction differs by "
              f"1 - |cos| > 1e-2 at some sample: {loose} of {nu}; largest QR spread "
              f"{[round(r['max_spread'], 1) for r in rs]}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="short runs")
    ap.add_argument("--cases", default=",".join(DEFAULT), help=f"of {', '.join(CASES)}")
    ap.add_argument("--n", type=int, default=N, help="grains (default 36)")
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
