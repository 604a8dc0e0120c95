"""The measured collision ensemble over density, dry and wet, D = 2 and 3 (issue 11, part 1).

Prints one JSON record per (case, density, seed) run of
:func:`wetgas.analysis.measure.measure_ensemble`, then one summary record per
(case, density) with seed-combined means and errors.  docs/assumptions.md quotes it.

    python benchmarks/assumptions_ensemble.py [--quick]
"""

from __future__ import annotations

import os

# one BLAS thread: the tangent QRs are small (2 D N x k), and threads on a shared 2-core
# machine made them 100x slower (measured 31 ms against 0.22 ms for 144 x 69)
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from wetgas.analysis.measure import measure_ensemble  # noqa: E402

CASES = {
    "dry2": dict(dim=2, n=400, model="dry", densities=[0.0025, 0.005, 0.01, 0.02, 0.05, 0.1]),
    "dry3": dict(dim=3, n=512, model="dry", densities=[0.003, 0.01, 0.03, 0.1]),
    "wet2_e0.1": dict(dim=2, n=400, model="minimal", eloss=0.1, rcrit=1.1,
                      thermostat="rescale", densities=[0.0255, 0.0637]),
    "wet2_e0.5": dict(dim=2, n=400, model="minimal", eloss=0.5, rcrit=1.1,
                      thermostat="rescale", densities=[0.0255, 0.0637]),
    "wet3_e0.1": dict(dim=3, n=512, model="minimal", eloss=0.1, rcrit=1.1,
                      thermostat="rescale", densities=[0.01, 0.03]),
}
KEYS = ("mean_xi_over_l", "mean_ln_xi_over_l", "mean_b", "recollision_fraction",
        "mean_t_free_nu")


def combine(values, errors):
    """Inverse-variance mean of seeds, error scaled up by the Birge ratio if they scatter."""
    v, e = np.asarray(values), np.asarray(errors)
    w = 1.0 / e**2
    m = float(np.sum(w * v) / np.sum(w))
    err = math.sqrt(1.0 / np.sum(w))
    if len(v) > 1:
        chi2 = float(np.sum(w * (v - m) ** 2)) / (len(v) - 1)
        err *= max(1.0, math.sqrt(chi2))
    return m, err


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="one density per case, 20k collisions")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--collisions", type=int, default=200_000)
    ap.add_argument("--seeds", type=int, default=2)
    a = ap.parse_args()
    for name in a.cases.split(","):
        case = dict(CASES[name])
        dens = case.pop("densities")[:1] if a.quick else case.pop("densities")
        C = 20_000 if a.quick else a.collisions
        for x in dens:
            runs = []
            for seed in range(1, a.seeds + 1):
                w0 = time.perf_counter()
                st, _ = measure_ensemble(density=x, collisions=C, seed=seed, temperature=1.0,
                                         **case)
                rec = {"case": name, "density": x, "seed": seed,
                       "wall_s": round(time.perf_counter() - w0, 2),
                       **{k: st[k] for k in KEYS}, **{k + "_error": st[k + "_error"]
                                                      for k in KEYS},
                       "encounters": st["encounters"],
                       "mean_free_path": st["mean_free_path"],
                       "consecutive_correlations": st["consecutive_correlations"],
                       "recollision_fraction_direct": st["recollision_fraction_direct"],
                       "collision_ensemble_prediction": st["collision_ensemble_prediction"],
                       "paper_prediction": st["paper_prediction"]}
                if "wet" in st:
                    rec["wet"] = st["wet"]
                runs.append(rec)
                print(json.dumps(rec), flush=True)
            summ = {"case": name, "density": x, "summary": True}
            for k in KEYS:
                summ[k], summ[k + "_error"] = combine([r[k] for r in runs],
                                                      [r[k + "_error"] for r in runs])
            cc = [r["consecutive_correlations"] for r in runs]
            for k in ("free_time", "impact_parameter", "mean_dot_vhat"):
                summ["corr_" + k], summ["corr_" + k + "_error"] = combine(
                    [c[k] for c in cc], [c[k + "_error"] for c in cc])
            pred = runs[0]["collision_ensemble_prediction"]
            for k in ("mean_xi_over_l", "mean_ln_xi_over_l"):
                summ[k + "_minus_chaos"] = summ[k] - pred[k]
                summ[k + "_minus_paper"] = summ[k] - runs[0]["paper_prediction"][k]
            print(json.dumps(summ), flush=True)


if __name__ == "__main__":
    main()
