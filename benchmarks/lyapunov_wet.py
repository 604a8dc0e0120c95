"""Wet square-well KSE vs theory: where the disagreement comes from (docs/tangent.md).

One run = one (E_loss/T, n sigma^2, N, seed) point: full Lyapunov spectrum with the
rescaling (default) or the Andersen-like thermostat, each with its exact linearisation
in the tangent driver.  Alongside the spectrum
the script records, on the *same* trajectory (a Simulation subclass injected into
wetgas.tangent.spectrum records the bond graph after every segment of the measurement):
  * f_cl3: fraction of particles in bonded clusters of size > 2, time-sampled
    at every re-orthonormalisation,
  * f_bound: fraction of particles in any bond,
  * cores per capture = (core + capture) / capture.

Usage:  python benchmarks/lyapunov_wet.py EPS NSIGMA2 N SEED [COLLISIONS [EVERY [THERMO]]]
prints one JSON line (EVERY: collisions between re-orthonormalisations, hence between
thermostat kicks, default N // 4; the kick's size f - 1 grows with it; THERMO: rescale,
the default, or andersen, re-drawing 10 % of the velocities at each kick).
python benchmarks/lyapunov_wet.py --table FILE.jsonl  averages the lines of FILE over
seeds (error: the larger of the seed scatter / sqrt(n) and the combined block errors)
and prints the table of docs/tangent.md.
"""
import json
import math
import sys
import time

import numpy as np

import wetgas.tangent.spectrum as T
from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state
from wetgas.sim.observables import cluster_sizes
from wetgas.theory.kse import kse_coefficients

RCRIT = 1.1
SAMPLES = []


class RecordingSimulation(Simulation):
    def run(self, *a, **kw):
        out = super().run(*a, **kw)
        st = self.state()
        size = cluster_sizes(st.bonds, st.n)  # per cluster: particles in clusters > k
        SAMPLES.append((float(size[size > 2].sum() / st.n), float(size[size > 1].sum() / st.n)))
        return out


T.Simulation = RecordingSimulation


def main():
    eps, ns2, N, seed = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
    coll = int(sys.argv[5]) if len(sys.argv) > 5 else 30000
    every = int(sys.argv[6]) if len(sys.argv) > 6 else max(1, N // 4)
    thermo = sys.argv[7] if len(sys.argv) > 7 else "rescale"
    phi = ns2 * math.pi / 4.0
    st = random_state(2, N, phi, seed=seed, rcrit=RCRIT)
    transient = coll // 10
    t0 = time.time()
    r = T.lyapunov_spectrum(st, model="squarewell", eloss=eps, rcrit=RCRIT, collisions=coll,
                            transient=transient, blocks=8, thermostat=thermo, seed=seed,
                            reortho_every=every)
    ntr = int(math.ceil(transient / every))
    s = np.array(SAMPLES[ntr:])  # measurement segments only
    th = {}
    for m in ("paper", "flux"):
        c = kse_coefficients(2, eps, RCRIT, model="squarewell", measure=m)
        th[m] = float(-c.A * math.log(r.density) + c.B)
    c = r.counts
    print(json.dumps({
        "eps": eps, "nsigma2": r.density, "N": N, "seed": seed, "collisions": coll,
        "every": every, "thermostat": thermo,
        "h_all": r.h_per_collision, "h_all_err": r.h_per_collision_error,
        "h_enc": r.h_per_encounter, "h_enc_err": r.h_per_encounter_error,
        "theory_paper": th["paper"], "theory_flux": th["flux"],
        "lambda1": float(r.exponents[0]), "cores_per_capture":
            (c["core"] + c["capture"]) / max(c["capture"], 1),
        "captures": c["capture"], "ruptures": c["rupture"],
        "f_cl3": float(s[:, 0].mean()), "f_bound": float(s[:, 1].mean()),
        "T": r.temperature, "mismatch": r.replay_mismatch, "wall_s": time.time() - t0}))


def table(path):
    rows = {}
    for line in open(path):
        d = json.loads(line)
        rows.setdefault((d["eps"], round(d["nsigma2"], 4), d["N"]), []).append(d)
    print("| E/T | n s^2 | N | seeds | h/(N nu_all) | h/(N nu_enc) | paper | flux |"
          " cores/capture | f_bound | f_cl>2 |")
    for key in sorted(rows):
        r = rows[key]
        out = [f"{key[0]:g}", f"{key[1]:g}", str(key[2]), str(len(r))]
        for q in ("h_all", "h_enc"):
            v = np.array([x[q] for x in r])
            be = np.sqrt(np.sum([x[q + "_err"] ** 2 for x in r])) / len(r)
            se = v.std(ddof=1) / math.sqrt(len(r)) if len(r) > 1 else 0.0
            out.append(f"{v.mean():.3f} +- {max(be, se):.3f}")
        out += [f"{r[0]['theory_paper']:.3f}", f"{r[0]['theory_flux']:.3f}"]
        for q in ("cores_per_capture", "f_bound", "f_cl3"):
            out.append(f"{np.mean([x[q] for x in r]):.3g}")
        print("| " + " | ".join(out) + " |")


if __name__ == "__main__":
    if sys.argv[1] == "--table":
        table(sys.argv[2])
    else:
        main()
