"""Lyapunov spectra: the tangent driver of a previous revision beside this tree's, run by run.

The previous revision's ``tangent/spectrum.py`` and ``tangent/_kernels.py`` are taken
with ``git show REV:path`` into a temporary directory and imported as a package of their
own (nothing of it enters wetgas).  Each pair runs the same case with the old and the
new code, alternating which goes first; on a shared machine only the pair-by-pair ratio
is trustworthy.  The first run of each side (numba compilation, caches) is not timed.

Usage:  python benchmarks/bench_tangent.py [CASE ...] [--pairs 3] [--rev 8c36a86]
        [--collisions C] [--threads 1] [--new-only] [--method halves|direct]
        [--baseline rev|direct]
        python benchmarks/bench_tangent.py --check [--rev 8c36a86]
        python benchmarks/bench_tangent.py CASE --fractions 0.6 0.75 0.85 [--pairs 2]
Cases:  full100 (N = 100 disks, n sigma^2 = 0.038, k = 2 D N = 400), dn100 (k = D N),
        full400 / dn400 (N = 400), k20_1000 (N = 1000 disks, n sigma^2 = 0.03, k = 20),
        k20_512 (N = 512 spheres, n sigma^3 = 0.03, k = 20), dn400_modes (N = 400,
        k = D N: the slowest positive exponents).
``--check`` runs both codes on one and the same trajectory (the new code's engine
pieces and QRs every 4 collisions, as the old code synchronised; states whose collision
counter is a multiple of 4): dry, wet, both thermostats, a 3-D staircase; it prints the
largest exponent difference (round-off, 1e-13, is expected) and whether the event counts
agree.

``--method`` is the new code's ``full_method`` for the full-spectrum cases (default: its
own default, 'halves').  ``--baseline direct`` puts this tree's code with
``full_method='direct'`` on the "old" side instead of the old revision (the halves'
own gain, same engine, same everything else).
``--fractions`` runs this tree's code alone on one trajectory (no thermostat: the QRs
do not touch it) with the adaptive interval's TARGET_FRACTION set to each value in turn
(rounds alternate the order), and compares every spectrum with a reference at
fraction 0.3 (precise, many QRs): largest |d lambda| (alone and relative to its block
error; summed over clusters of exponents closer than 2e-3, whose members mix), d h_KS,
QRs, redone, time.
``--threads`` sets OpenBLAS' thread count (environment, before numpy is imported; the
new code's ``blas_threads`` too).
Prints one JSON line per run (case, code, collisions/s, wall, lambda_1, h_KS with block
errors, QRs, segments redone, worst spread) and one per pair (the ratio), with the
``uptime`` load average before and after.
"""

from __future__ import annotations

import argparse
import os
import sys

CASES = {  # dim, N, n sigma^D, k (None = 2 D N; 'DN' = D N), collisions per run
    "full100": (2, 100, 0.038, None, 20000),
    "dn100": (2, 100, 0.038, "DN", 40000),
    "full400": (2, 400, 0.038, None, 8000),
    "dn400": (2, 400, 0.038, "DN", 16000),
    "k20_1000": (2, 1000, 0.03, 20, 300000),
    "k20_512": (3, 512, 0.03, 20, 300000),
}


def _args(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*", default=["full100", "dn100", "k20_1000", "k20_512"])
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--rev", default="8c36a86", help="the old revision (git)")
    ap.add_argument("--collisions", type=int, default=None, help="override per run")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--new-only", action="store_true")
    ap.add_argument("--method", choices=["halves", "direct"], default=None,
                    help="the new code's full_method (default: its default)")
    ap.add_argument("--baseline", choices=["rev", "direct"], default="rev",
                    help="old side: the old revision, or this tree with full_method='direct'")
    ap.add_argument("--check", action="store_true", help="old = new on one trajectory")
    ap.add_argument("--fractions", type=float, nargs="+", default=None,
                    help="TARGET_FRACTION values to compare on one trajectory")
    a = ap.parse_args(argv)
    for c in a.cases:
        if c not in CASES:
            ap.error(f"unknown case {c!r}: one of {', '.join(CASES)}")
    return a


def _old_package(rev: str, root: str):
    """Import the old revision's tangent driver as package ``wetgas_tangent_old``."""
    import importlib
    import subprocess
    import tempfile

    tmp = tempfile.mkdtemp(prefix="bench_tangent_")
    pkg = os.path.join(tmp, "wetgas_tangent_old")
    os.mkdir(pkg)
    for name in ("spectrum.py", "_kernels.py"):
        src = subprocess.run(["git", "-C", root, "show", f"{rev}:src/wetgas/tangent/{name}"],
                             check=True, capture_output=True, text=True).stdout
        src = src.replace("from wetgas.tangent import _kernels", "from wetgas_tangent_old "
                          "import _kernels")
        with open(os.path.join(pkg, name), "w") as fh:
            fh.write(src)
    open(os.path.join(pkg, "__init__.py"), "w").close()
    sys.path.insert(0, tmp)
    return importlib.import_module("wetgas_tangent_old.spectrum")


def main(argv=None):
    a = _args(argv)
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                "NUMBA_NUM_THREADS"):
        os.environ[var] = str(a.threads)
    import json
    import time

    from wetgas.sim.initial import random_state
    from wetgas.sim.observables import packing_fraction
    from wetgas.tangent import spectrum as new

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    if a.fractions:
        _fractions(a, new, json)
        return
    old = (None if a.new_only else new if a.baseline == "direct"
           else _old_package(a.rev, root))
    if a.check:
        _check(old, new, json)
        return

    def load():
        return os.getloadavg()[0]

    def one(code, mod, case, warm=False):
        D, N, dens, k, C = CASES[case]
        C = a.collisions or C
        k = 2 * D * N if k is None else (D * N if k == "DN" else k)
        st = random_state(D, N, packing_fraction(D, dens), seed=1)
        if warm:
            C = max(200, N)
        t0 = time.perf_counter()
        full = k == 2 * D * N
        extra = ({"blas_threads": a.threads, "full_method": a.method if full else None}
                 if code == "new"
                 else {"blas_threads": a.threads, "full_method": "direct"}
                 if a.baseline == "direct" else {})
        r = mod.lyapunov_spectrum(st, collisions=C, k=k, blocks=4, **extra)
        wall = time.perf_counter() - t0
        rec = {"case": case, "code": code, "dim": D, "n": N, "n_sigma_D": dens, "k": k,
               "collisions": C, "threads": a.threads, "wall_s": wall,
               "coll_per_s": C / wall, "lambda_1": float(r.exponents[0]),
               "lambda_1_err": float(r.errors[0]), "h_ks": r.ks_entropy,
               "h_ks_err": r.ks_error,
               "qrs": getattr(r, "reorthonormalisations", None),
               "redone": getattr(r, "redone", None),
               "max_spread": getattr(r, "max_spread", None),
               "full_method": getattr(r, "full_method", "direct")}
        if k == 2 * D * N:
            rec["sum_over_lambda1"] = float(r.exponents.sum() / r.exponents[0])
        return rec

    for case in a.cases:
        sides = [("new", new)] + ([] if old is None else [("old", old)])
        for code, mod in sides:
            one(code, mod, case, warm=True)
        for p in range(a.pairs):
            order = sides if p % 2 == 0 else sides[::-1]
            recs = {}
            l0 = load()
            for code, mod in order:
                rec = one(code, mod, case)
                rec["load_before"], rec["load_after"] = l0, load()
                recs[code] = rec
                print(json.dumps(rec), flush=True)
            if old is not None:
                ratio = recs["new"]["coll_per_s"] / recs["old"]["coll_per_s"]
                print(json.dumps({"case": case, "pair": p, "first": order[0][0],
                                  "speedup_new_over_old": ratio,
                                  "seconds_per_1e6_new": 1e6 / recs["new"]["coll_per_s"],
                                  "seconds_per_1e6_old": 1e6 / recs["old"]["coll_per_s"],
                                  "load": [l0, load()]}), flush=True)


def _fractions(a, new, json):
    """TARGET_FRACTION on one trajectory: precision (against fraction 0.3) and time."""
    import time

    import numpy as np

    from wetgas.sim.initial import random_state
    from wetgas.sim.observables import packing_fraction

    default = new.TARGET_FRACTION
    for case in a.cases:
        D, N, dens, k, C = CASES[case]
        C = a.collisions or C
        k = 2 * D * N if k is None else (D * N if k == "DN" else k)
        st = random_state(D, N, packing_fraction(D, dens), seed=1)
        kw = {"collisions": C, "k": k, "blocks": 4, "blas_threads": a.threads,
              "full_method": a.method if k == 2 * D * N else None}

        def run(f, st=st, kw=kw):
            new.TARGET_FRACTION = f
            try:
                t0 = time.perf_counter()
                r = new.lyapunov_spectrum(st, **kw)
                return r, time.perf_counter() - t0
            finally:
                new.TARGET_FRACTION = default

        run(a.fractions[0])  # warm-up (compilation)
        ref = run(0.3)[0]
        # clusters of near-degenerate exponents (closer than 2e-3): their members mix
        cluster = np.cumsum(np.r_[0, np.diff(ref.exponents) < -2e-3])
        for p in range(a.pairs):
            for f in (a.fractions if p % 2 == 0 else a.fractions[::-1]):
                r, wall = run(f)
                d = r.exponents - ref.exponents
                dc = np.abs(np.bincount(cluster, weights=d))
                ec = np.sqrt(np.bincount(cluster, weights=r.errors ** 2))
                print(json.dumps({
                    "case": case, "round": p, "fraction": f, "k": k,
                    "full_method": r.full_method, "collisions": C, "wall_s": wall,
                    "seconds_per_1e6": 1e6 * wall / C, "qrs": r.reorthonormalisations,
                    "redone": r.redone, "max_spread": r.max_spread,
                    "max_abs_dlambda": float(np.max(np.abs(d))),
                    "max_dlambda_over_err": float(np.max(np.abs(d) / r.errors)),
                    "max_cluster_d_over_err": float(np.max(dc / ec)),
                    "dh_ks": r.ks_entropy - ref.ks_entropy, "h_ks_err": r.ks_error,
                    "lambda_1": float(r.exponents[0]), "load": os.getloadavg()[0]}),
                    flush=True)


def _check(old, new, json):
    import numpy as np

    from wetgas.sim.initial import random_state

    wet = {"model": "squarewell", "rcrit": 1.5, "eloss": 0.5}
    cases = [
        ("dry", random_state(2, 16, 0.05, seed=3), {"collisions": 2000, "transient": 200}),
        ("wet E/T=0.003", random_state(2, 16, 0.05, seed=12, rcrit=1.1),
         {"model": "squarewell", "eloss": 0.003, "rcrit": 1.1, "collisions": 3000,
          "transient": 400}),
        ("wet rescale", random_state(2, 16, 0.05, seed=6, rcrit=1.5),
         {**wet, "collisions": 400, "thermostat": "rescale"}),
        ("wet andersen", random_state(2, 16, 0.05, seed=6, rcrit=1.5),
         {**wet, "collisions": 400, "thermostat": "andersen", "andersen_fraction": 0.25}),
        ("3-D staircase e=0.9", random_state(3, 27, 0.05, seed=2, rcrit=1.5),
         {"model": "extended", "eloss": 0.5, "rcrit": 1.5, "steps": 3, "collisions": 300,
          "restitution": 0.9}),
    ]
    for name, st, kw in cases:
        assert st.counter("collisions") % 4 == 0
        ra = old.lyapunov_spectrum(st, reortho_every=4, blocks=2, **kw)
        rb = new.lyapunov_spectrum(st, reortho_every=4, chunk=4, blocks=2,
                                   full_method="direct", **kw)
        # the directions the Andersen kicks annihilate (below -1: round-off in both) left out
        ok = np.isfinite(ra.exponents) & (ra.exponents > -1.0)
        print(json.dumps({"case": name, "same_counts": ra.counts == rb.counts,
                          "same_temperatures": ra.temperature == rb.temperature,
                          "h_old": ra.ks_entropy, "h_new": rb.ks_entropy,
                          "max_abs_dlambda": float(np.max(np.abs(ra.exponents
                                                                 - rb.exponents)[ok]))}),
              flush=True)


if __name__ == "__main__":
    main()
