"""KS entropy per collision of dry hard disks / spheres against N (docs/tangent.md).

At one density, h_KS/(N nu) is measured from the full Lyapunov spectrum for several N,
with B_D = h/(N nu) - A_D ln(1/(n sigma^D)) and the exact leading coefficient
A_D = (D - 1)/2 (1/2 for disks, 1 for spheres).  The question it answered first: is the
B_2 = 0.63-0.66 we measured at N = 16-36 below the literature's 0.68 because N is small?

Usage:  python benchmarks/lyapunov_dry_n.py [--dim 2] [--density 0.0382]
        [--n 16 36 64 100 196] [--per-particle 600] [--seeds 5 6]
        [--thermostat none|rescale|andersen]  (the kick's own effect on h)
Prints one JSON line per (N, seed): D, N, seed, collisions, h/(N nu) with its block
error, B_D, lambda_1, the wall time.
"""

from __future__ import annotations

import argparse
import json
import math
import time

from wetgas.sim.initial import random_state
from wetgas.sim.observables import packing_fraction
from wetgas.tangent.spectrum import lyapunov_spectrum


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dim", type=int, choices=(2, 3), default=2)
    ap.add_argument("--density", type=float, default=0.0382, help="n sigma^D")
    ap.add_argument("--n", type=int, nargs="+", default=[16, 36, 64, 100, 196])
    ap.add_argument("--per-particle", type=int, default=600,
                    help="measured collisions per particle")
    ap.add_argument("--seeds", type=int, nargs="+", default=[5, 6])
    ap.add_argument("--thermostat", choices=("none", "rescale", "andersen"), default="none")
    a = ap.parse_args(argv)
    phi = packing_fraction(a.dim, a.density)
    A = 0.5 * (a.dim - 1)
    for n in a.n:
        for seed in a.seeds:
            st = random_state(a.dim, n, phi, temperature=1.0, seed=seed)
            t0 = time.perf_counter()
            r = lyapunov_spectrum(st, model="dry", collisions=a.per_particle * n,
                                  transient=100 * n, blocks=8, seed=seed,
                                  thermostat=False if a.thermostat == "none" else a.thermostat)
            b = r.h_per_collision - A * math.log(1.0 / a.density)
            print(json.dumps({"dim": a.dim, "n": n, "seed": seed, "n_sigma_D": a.density,
                              "thermostat": a.thermostat,
                              "collisions": r.collisions,
                              "h_per_collision": r.h_per_collision,
                              "h_per_collision_error": r.h_per_collision_error,
                              "B_D": b, "lambda_1": float(r.exponents[0]),
                              "wall_s": time.perf_counter() - t0}), flush=True)


if __name__ == "__main__":
    main()
