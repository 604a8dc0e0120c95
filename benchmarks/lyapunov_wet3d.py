"""Wet square-well spheres (3-D): KS entropy per encounter over density (docs/tangent.md).

Full Lyapunov spectra with the rescaling thermostat at r_crit = 1.1 sigma, two seeds per
density, 600 N measured collisions after 100 N of transient; compare with the dry run of
``lyapunov_dry_n.py --dim 3`` at the same N and densities.

Usage:  python benchmarks/lyapunov_wet3d.py EPS [N] [--density 0.003 0.01 0.03 0.1]
Prints one JSON line per (density, seed): h/(N nu_enc) with its block error, h/(N nu),
cores per capture (a bound pair's internal cores plus its capture, per capture), the
theory's -A ln(n sigma^3) + B in both measures, the wall time.
"""

from __future__ import annotations

import argparse
import json
import math
import time

from wetgas.sim.initial import random_state
from wetgas.sim.observables import packing_fraction
from wetgas.tangent.spectrum import lyapunov_spectrum
from wetgas.theory.kse import kse_coefficients

RCRIT = 1.1


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("eps", type=float, help="E_loss / T")
    ap.add_argument("n", type=int, nargs="?", default=64)
    ap.add_argument("--density", type=float, nargs="+", default=[0.003, 0.01, 0.03, 0.1])
    ap.add_argument("--seeds", type=int, nargs="+", default=[5, 6])
    a = ap.parse_args(argv)
    theory = {m: kse_coefficients(3, a.eps, RCRIT, model="squarewell", measure=m)
              for m in ("paper", "flux")}
    for d in a.density:
        for seed in a.seeds:
            st = random_state(3, a.n, packing_fraction(3, d), temperature=1.0, seed=seed,
                              rcrit=RCRIT)
            t0 = time.perf_counter()
            r = lyapunov_spectrum(st, model="squarewell", eloss=a.eps, rcrit=RCRIT,
                                  collisions=600 * a.n, transient=100 * a.n, blocks=8,
                                  thermostat="rescale", seed=seed)
            c = r.counts
            print(json.dumps({
                "eps": a.eps, "n": a.n, "seed": seed, "n_sigma_D": r.density,
                "h_enc": r.h_per_encounter, "h_enc_err": r.h_per_encounter_error,
                "h_all": r.h_per_collision,
                "cores_per_capture": (c["core"] + c["capture"]) / max(c["capture"], 1),
                **{f"theory_{m}": float(-t.A * math.log(r.density) + t.B)
                   for m, t in theory.items()},
                "wall_s": time.perf_counter() - t0}), flush=True)


if __name__ == "__main__":
    main()
