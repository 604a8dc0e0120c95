"""B_D of the Kac (molecular-chaos) hard-sphere process from its tangent dynamics.

Usage:  python benchmarks/kac_lyapunov.py [--cases 2:36:0.001,3:27:0.001] [--seeds 2]
        [--collisions C] [--blocks 10]
Each case is dim:N:density.  One JSON line per run (h/(N nu) with its block error, the
B_D estimate h/(N nu) - (D-1)/2 ln(1/n sigma^D), the QR interval, the worst spread, the wall
time) and one per case (the inverse-variance mean over seeds with a Birge factor).
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from wetgas.analysis.kac_lyapunov import kac_lyapunov


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="2:16:0.001,2:36:0.001,2:36:0.01,2:100:0.001,"
                    "3:27:0.001,3:27:0.01,3:64:0.001")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--collisions", type=int, default=None,
                    help="per run (default 1500 N)")
    ap.add_argument("--blocks", type=int, default=10)
    a = ap.parse_args(argv)
    for case in a.cases.split(","):
        dim, n, density = case.split(":")
        dim, n, density = int(dim), int(n), float(density)
        C = a.collisions or 1500 * n
        vals, errs = [], []
        for seed in range(1, a.seeds + 1):
            t0 = time.perf_counter()
            r = kac_lyapunov(dim, n, density, collisions=C, seed=seed, blocks=a.blocks)
            vals.append(r.b_estimate)
            errs.append(r.h_per_collision_error)
            print(json.dumps({"dim": dim, "n": n, "density": density, "seed": seed,
                              "collisions": C, "h_per_collision": r.h_per_collision,
                              "error": r.h_per_collision_error, "B": r.b_estimate,
                              "qr_every": r.qr_every, "worst_spread": r.worst_spread,
                              "redone": r.redone, "wall_s": time.perf_counter() - t0}),
                  flush=True)
        w = 1.0 / np.square(errs)
        mean = float(np.sum(w * vals) / np.sum(w))
        err = float(1.0 / math.sqrt(np.sum(w)))
        chi2 = float(np.sum(w * np.square(np.asarray(vals) - mean)))
        birge = math.sqrt(max(1.0, chi2 / max(1, len(vals) - 1)))
        print(json.dumps({"case": case, "B": mean, "B_error": err * birge,
                          "chi2": chi2, "seeds": len(vals)}), flush=True)


if __name__ == "__main__":
    main()
