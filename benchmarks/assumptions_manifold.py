"""E^u against velocity space over density, dry and wet (issue 11, part 2).

One JSON record per (case, density, seed) run of
:func:`wetgas.analysis.manifold.measure_manifold`; docs/assumptions.md quotes them.

    python benchmarks/assumptions_manifold.py [--quick] [--cases dry2,...]
"""

from __future__ import annotations

import os

# one BLAS thread: the tangent QRs are small (2 D N x k), and threads on a shared 2-core
# machine made them 100x slower (measured 31 ms against 0.22 ms for 144 x 69)
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

from wetgas.analysis.manifold import measure_manifold  # noqa: E402

CASES = {
    "dry2": dict(dim=2, n=36, per_collision=True, densities=[0.005, 0.01, 0.02, 0.05, 0.1]),
    "dry3": dict(dim=3, n=27, per_collision=True, densities=[0.01, 0.03, 0.1]),
    "wet2_e0.1": dict(dim=2, n=36, model="minimal", eloss=0.1, rcrit=1.1, per_collision=True,
                      thermostat="rescale", densities=[0.0255, 0.0637]),
    "wet2_e0.5": dict(dim=2, n=36, model="minimal", eloss=0.5, rcrit=1.1, per_collision=True,
                      thermostat="rescale", densities=[0.0255, 0.0637]),
}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="one density per case, short runs")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--per-grain", type=int, default=200,
                    help="sampled collisions per grain (transient: 100 per grain)")
    ap.add_argument("--seeds", type=int, default=1)
    a = ap.parse_args()
    for name in a.cases.split(","):
        case = dict(CASES[name])
        dens = case.pop("densities")
        dens = dens[:1] if a.quick else dens
        per = 20 if a.quick else a.per_grain
        for x in dens:
            for seed in range(1, a.seeds + 1):
                w0 = time.perf_counter()
                r = measure_manifold(density=x, collisions=per * case["n"],
                                     transient=100 * case["n"], seed=seed, **case)
                print(json.dumps({"case": name, "wall_s": round(time.perf_counter() - w0, 1),
                                  **r}), flush=True)


if __name__ == "__main__":
    main()
