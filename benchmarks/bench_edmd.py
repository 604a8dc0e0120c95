"""Benchmarks of the EDMD engine (numbers go to docs/performance.md).

Usage::

    python benchmarks/bench_edmd.py dry --n 32000 --phi 0.25 --collisions 2000000
    python benchmarks/bench_edmd.py dry --n 32000 --phi 0.05 --delta 0.5 1.0 1.5
    python benchmarks/bench_edmd.py dry --n 32000 --phi 0.05 --ahead 0 0.5 0.9
    python benchmarks/bench_edmd.py wet --n 32000 --phi 0.25      # eps = 0.1, r_crit = 1.07
    python benchmarks/bench_edmd.py memory --n 1000000 --phi 0.25
    python benchmarks/bench_edmd.py compile                       # cold numba compile time
    python benchmarks/bench_edmd.py bonds     # paper's bond-number figure: P(k), P(2)/P(1)
    python benchmarks/bench_edmd.py bound     # bound fraction of new bridges vs theory
    python benchmarks/bench_edmd.py fresh --n 4000 --phi 0.25  # new bridges disturbed
                                                               # before reaching r_crit

Every line printed is one JSON record with N, phi, the machine load (``uptime``) and the
result.  One core: run with NUMBA_NUM_THREADS=1 (the kernels are serial anyway).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time


def _load():
    try:
        return os.getloadavg()[0]
    except OSError:
        return None


def _machine():
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return cpu


def _state(n, phi, seed, dim=3):
    from wetgas.sim.initial import random_state

    return random_state(dim, n, phi, temperature=1.0, seed=seed)


def bench_run(kind, n, phi, collisions, deltas, seed, dim, warmup, repeat, aheads=(None,)):
    from wetgas.sim import _kernels as K
    from wetgas.sim.engine import Simulation

    st = _state(n, phi, seed, dim)
    for delta, ahead in [(d, a) for d in deltas for a in aheads]:
        for _ in range(repeat):
            kw = {} if delta is None else {"delta": delta}
            if kind == "wet":
                # E_loss / T = 0.1, r_crit = 1.07, thermostat so that T stays at 1
                sim = Simulation(st, model="minimal", eloss=0.1, rcrit=1.07, thermostat=True,
                                 temperature=1.0, **kw)
            else:
                sim = Simulation(st, model="dry", **kw)
            if ahead is not None:  # sphere placement (kernels' SPHERE_AHEAD by default)
                sim.fp[K.P_AHEAD] = ahead
                sim._build()
            sim.run(collisions=warmup)
            sim.mark()
            c0 = sim.counters()
            load0 = _load()
            cpu0 = time.process_time()
            sim.run(collisions=collisions)
            cpu = time.process_time() - cpu0  # excludes time the process was descheduled
            s = sim.summary()
            c1 = sim.counters()
            dc = {k: v - c0[k] for k, v in c1.items()}
            # impulsive events: everything that changes two velocities (core collisions,
            # ruptures, reflections, staircase steps), i.e. all events but the rebuilds
            impulsive = dc["events"] - dc["rebuilds"]
            rec = {"bench": kind, "dim": dim, "n": n, "phi": phi, "delta": sim.params["delta"],
                   "ahead": float(sim.fp[K.P_AHEAD]),
                   "collisions": s["collisions"], "events": s["events"], "wall_s": s["wall_s"],
                   "collisions_per_s": s["collisions_per_s"], "events_per_s": s["events_per_s"],
                   "us_per_collision": 1e6 * s["wall_s"] / max(s["collisions"], 1),
                   "impulsive_per_collision": impulsive / max(s["collisions"], 1),
                   "us_per_impulsive_event": 1e6 * s["wall_s"] / max(impulsive, 1),
                   "cpu_s": cpu, "collisions_per_cpu_s": s["collisions"] / max(cpu, 1e-300),
                   "counters": c1,
                   "ledger_error": s["energy_ledger_error"], "load_before": load0,
                   "load_after": _load(), "machine": _machine()}
            print(json.dumps(rec), flush=True)


def bench_memory(n, phi, seed, dim):
    import numpy as np

    from wetgas.sim.engine import Simulation

    t0 = time.perf_counter()
    st = _state(n, phi, seed, dim) if n <= 200000 else _lattice_state(n, phi, seed, dim)
    t_init = time.perf_counter() - t0
    sim = Simulation(st, model="minimal", eloss=0.1, rcrit=1.07)
    nbytes = sum(v.nbytes for v in vars(sim).values() if isinstance(v, np.ndarray))
    t0 = time.perf_counter()
    sim.run(collisions=2 * n)
    s = sim.summary()
    import resource

    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(json.dumps({"bench": "memory", "dim": dim, "n": n, "phi": phi,
                      "engine_bytes": nbytes, "bytes_per_particle": nbytes / n,
                      "max_rss_bytes": rss, "init_s": t_init,
                      "run_s": time.perf_counter() - t0,
                      "collisions_per_s": s["collisions_per_s"], "load": _load(),
                      "machine": _machine()}), flush=True)


def _lattice_state(n, phi, seed, dim):
    """A displaced-lattice state without melting (the melt of 1e6 particles is a run)."""
    from wetgas.sim.initial import random_state

    return random_state(dim, n, phi, seed=seed, melt=0.0)


def bench_compile():
    code = ("import time; t=time.perf_counter(); from wetgas.sim.initial import random_state;"
            "from wetgas.sim.engine import Simulation;"
            "s=random_state(3, 64, 0.2, seed=0, melt=1);"
            "sim=Simulation(s, model='minimal', eloss=0.1, rcrit=1.1); sim.run(collisions=10);"
            "print(time.perf_counter()-t)")
    out = {}
    for label, env in (("cold", {"WETGAS_NUMBA_CACHE": "0"}), ("cached", {})):
        e = dict(os.environ, **env)
        # warm the cache first for the cached measurement
        subprocess.run([sys.executable, "-c", code], env=e, capture_output=True, check=True)
        r = subprocess.run([sys.executable, "-c", code], env=e, capture_output=True,
                           text=True, check=True)
        out[label + "_s"] = float(r.stdout.strip().splitlines()[-1])
    print(json.dumps({"bench": "compile", **out, "load": _load(), "machine": _machine()}))


def bench_bonds(n, seed, ratios=(10.0, 5.0, 2.0, 1.0), rcrit=1.07):
    """3-D, n sigma^3 = 0.074, thermostatted square-well gas: time-averaged P(k)."""
    import numpy as np

    from wetgas.sim import observables as ob
    from wetgas.sim.engine import Simulation
    from wetgas.sim.initial import random_state

    phi = ob.packing_fraction(3, 0.074)
    for t_over_e in ratios:
        st = random_state(3, n, phi, temperature=1.0, seed=seed, rcrit=rcrit)
        sim = Simulation(st, model="minimal", eloss=1.0 / t_over_e, rcrit=rcrit,
                         thermostat=True, temperature=1.0, chunk=n)
        sim.run(collisions=50 * n)
        hist, clusters = [], []
        for _ in range(100):
            sim.run(collisions=n)
            hist.append(ob.bond_histogram(sim.bond_numbers(), kmax=13))
            clusters.append(ob.cluster_sizes(sim.state().bonds, n).max())
        p = np.mean(hist, axis=0)
        err = np.std(hist, axis=0) / np.sqrt(len(hist))
        print(json.dumps({"bench": "bonds", "n": n, "n_sigma3": 0.074, "rcrit": rcrit,
                          "T_over_Eloss": t_over_e, "P_k": p[:6].round(6).tolist(),
                          "P_k_err": err[:6].round(6).tolist(),
                          "P2_over_P1": float(p[2] / p[1]) if p[1] else None,
                          "largest_cluster_mean": float(np.mean(clusters)),
                          "load": _load()}), flush=True)


def bench_bound(seed):
    """Bound fraction of new bridges (thermostatted, dilute) against the two measures."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "tests" / "validation" / "test_edmd_wet.py"
    spec = importlib.util.spec_from_file_location("test_edmd_wet", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for eps in (0.1, 0.3, 1.0, 3.0):
        r = mod.check_bound_fraction(eps, collisions=150_000, seed=seed)
        print(json.dumps({"bench": "bound", "rcrit": 1.05, "phi": 0.005, **r}), flush=True)


def first_arrival_interruptions(log):
    """Of the bridges formed in an event log, how many reach r_crit first undisturbed.

    A new bridge (capture of i and j) is *undisturbed* if neither i nor j takes part in
    any other velocity-changing event before the pair's first arrival at r_crit (its
    rupture or reflection); rebuilds change no velocity and are not logged.  This is the
    case an announced-rupture scheme (each capture predicting its rupture as a kink of
    both paths) would handle without re-predicting; every disturbed bridge would cost an
    extra prediction of the partner instead.  Returns (undisturbed, disturbed).
    """
    pending = {}  # particle -> set of its pending new-bridge pairs
    ok = bad = 0
    for kind, a, b in zip(log["kind"], log["i"].tolist(), log["j"].tolist(), strict=True):
        pair = (min(a, b), max(a, b))
        if kind in ("rupture", "reflection") and pair in pending.get(a, ()):
            ok += 1
            pending[a].discard(pair)
            pending[b].discard(pair)
            continue
        for x in (a, b):
            for q in list(pending.get(x, ())):
                bad += 1
                pending[q[0]].discard(q)
                pending[q[1]].discard(q)
        if kind == "capture":
            pending.setdefault(a, set()).add(pair)
            pending.setdefault(b, set()).add(pair)
    return ok, bad


def bench_fresh(n, phi, seed, collisions=200_000):
    """How often a new bridge reaches r_crit before either grain has another event
    (E_loss / T = 0.1, r_crit = 1.07, thermostat): the announced-rupture question."""
    import numpy as np

    from wetgas.sim.engine import Simulation

    st = _state(n, phi, seed)
    sim = Simulation(st, model="minimal", eloss=0.1, rcrit=1.07, thermostat=True,
                     temperature=1.0, log_events=True)
    sim.run(collisions=10 * n)
    sim.event_log()
    sim.run(collisions=collisions)
    log = sim.event_log()
    ok, bad = first_arrival_interruptions(log)
    tot = ok + bad
    f = bad / tot
    print(json.dumps({"bench": "fresh", "n": n, "phi": phi, "new_bridges": tot,
                      "disturbed_fraction": f,
                      "disturbed_fraction_err": (f * (1 - f) / tot) ** 0.5,
                      # velocity-changing events per core collision (a capture is one)
                      "pair_events_per_collision": len(log["kind"]) / int(
                          np.isin(log["kind"], ("core", "capture")).sum()),
                      "load": _load()}), flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("dry", "wet", "memory", "compile", "bonds", "bound",
                                     "fresh"))
    ap.add_argument("--n", type=int, default=32000)
    ap.add_argument("--phi", type=float, default=0.25)
    ap.add_argument("--dim", type=int, default=3)
    ap.add_argument("--collisions", type=int, default=2_000_000)
    ap.add_argument("--warmup", type=int, default=200_000)
    ap.add_argument("--delta", type=float, nargs="*", default=[None])
    ap.add_argument("--ahead", type=float, nargs="*", default=[None],
                    help="sphere centre placed ahead by this fraction of delta")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    if a.what in ("dry", "wet"):
        bench_run(a.what, a.n, a.phi, a.collisions, a.delta, a.seed, a.dim, a.warmup, a.repeat,
                  a.ahead)
    elif a.what == "memory":
        bench_memory(a.n, a.phi, a.seed, a.dim)
    elif a.what == "bonds":
        bench_bonds(min(a.n, 4000), a.seed)
    elif a.what == "bound":
        bench_bound(a.seed)
    elif a.what == "fresh":
        bench_fresh(a.n, a.phi, a.seed)
    else:
        bench_compile()


if __name__ == "__main__":
    main()
