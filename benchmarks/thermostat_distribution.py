"""What each thermostat does to the velocity distribution of a wet gas (docs/user-guide.md).

A thermostatted wet gas: the rescaling kick multiplies every velocity by one factor, so
it keeps the *shape* the bridges give the distribution; the Andersen kick re-draws a
fraction of the velocities from Maxwell's distribution.  For each thermostat and seed
this script runs the engine (square well, ``model='minimal'``) and measures, over the
measured part:

* ``bound_fraction``: new bridges whose first arrival at r_crit reflects (the pair stays
  bound), over all new bridges -- against the theory's P_bound in the flux measure
  (colliding Maxwell pairs) and the paper measure;
* ``kurtosis``: <v^4> / <v^2>^2 of single-particle velocities over D (D + 2) / D^2, the
  Maxwell value (1 for Maxwell), averaged over snapshots every N collisions;
* ``slow_excess``: the fraction of particles with m v^2 / 2 < E_loss over Maxwell's at the
  measured temperature (1 for Maxwell);
* ``free``: the fraction of particles without a bridge at the end.

Prints one JSON record per (thermostat, seed) and one summary per thermostat (mean and
standard error over seeds).

Usage:  python benchmarks/thermostat_distribution.py [--dim 3 --n 1000 --phi 0.039
        --eloss 0.5 --rcrit 1.07 --warmup 50000 --collisions 200000 --every 100
        --seeds 1 2 3]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state
from wetgas.theory.kse import kse_coefficients


def maxwell_below(dim: int, x: float) -> float:
    """P(m v^2 / (2 T) < x) for Maxwell's distribution in D = 2 or 3."""
    if dim == 2:
        return 1.0 - math.exp(-x)
    return math.erf(math.sqrt(x)) - 2.0 * math.sqrt(x / math.pi) * math.exp(-x)


def measure(args, thermostat: str, seed: int) -> dict:
    state = random_state(args.dim, args.n, args.phi, temperature=1.0, seed=seed,
                         rcrit=args.rcrit)
    kw = {"thermostat_every": args.every} if thermostat == "rescale" else {
        "chunk": args.every, "andersen_fraction": args.fraction}
    sim = Simulation(state, model="minimal", eloss=args.eloss, rcrit=args.rcrit,
                     thermostat=thermostat, temperature=1.0, seed=seed, **kw)
    sim.run(collisions=args.warmup)
    sim.mark()
    kurt, slow = [], []
    D = args.dim
    t0 = time.perf_counter()
    for _ in range(args.collisions // args.n):
        sim.run(collisions=args.n)
        v = sim.state().vel
        v2 = np.sum(v * v, axis=1)
        T = float(np.mean(v2)) / D
        kurt.append(float(np.mean(v2 * v2) / np.mean(v2) ** 2) * D / (D + 2))
        slow.append(float(np.mean(0.5 * v2 < args.eloss)) / maxwell_below(D, args.eloss / T))
    s = sim.summary()
    b, sc = s["new_bridges_bound"], s["new_bridges_scattered"]
    return {"thermostat": thermostat, "seed": seed, "bound_fraction": b / (b + sc),
            "new_bridges": b + sc, "kurtosis": float(np.mean(kurt)),
            "slow_excess": float(np.mean(slow)), "free": s["bond_histogram"][0],
            "temperature": s["temperature"], "thermostat_every": s["thermostat_every"],
            "andersen_fraction": s["andersen_fraction"],
            "wall_s": time.perf_counter() - t0}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dim", type=int, default=3)
    p.add_argument("--n", type=int, default=1000)
    p.add_argument("--phi", type=float, default=0.039)
    p.add_argument("--eloss", type=float, default=0.5)
    p.add_argument("--rcrit", type=float, default=1.07)
    p.add_argument("--warmup", type=int, default=50000)
    p.add_argument("--collisions", type=int, default=200000)
    p.add_argument("--every", type=int, default=100, help="collisions between kicks")
    p.add_argument("--fraction", type=float, default=0.1, help="Andersen fraction")
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    args = p.parse_args()
    theory = {m: float(kse_coefficients(args.dim, args.eloss, args.rcrit, model="squarewell",
                                        measure=m, include_b=False).P_bound)
              for m in ("flux", "paper")}
    print(json.dumps({"theory_bound_fraction": theory, **vars(args)}))
    for thermostat in ("rescale", "andersen"):
        rows = [measure(args, thermostat, s) for s in args.seeds]
        for r in rows:
            print(json.dumps(r))
        out = {"thermostat": thermostat, "seeds": len(rows)}
        for key in ("bound_fraction", "kurtosis", "slow_excess", "free"):
            x = np.array([r[key] for r in rows])
            err = float(x.std(ddof=1) / math.sqrt(len(x))) if len(x) > 1 else None
            out[key] = [float(x.mean()), err]
        print(json.dumps(out))


if __name__ == "__main__":
    main()
