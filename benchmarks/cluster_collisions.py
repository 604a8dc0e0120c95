"""Core collisions of the wet gas sorted by the size of the bridged cluster they happen in.

With the isolated-cluster entropies g_s (benchmarks/cluster_entropy.py) this gives the
cluster part of the KS entropy per encounter that the mechanism "clusters of three or more
grains are chaotic, bound pairs are not" predicts:
    h/(N nu_enc) - binary part = (1/2) sum_s (C_s / C_capture) g_s,
C_s the core collisions (captures included) inside clusters of s grains after the event.
A plain EDMD run with its event log (no tangent space): a cheap prediction of what the
tangent-space measurement (wetgas lyapunov) should find.

    python benchmarks/cluster_collisions.py --eloss-over-t 0.3 --density 0.001 --seeds 1 2
"""

from __future__ import annotations

import argparse
import json
import math
from collections import defaultdict

from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state


def cluster_size(adj, i):
    seen, todo = {i}, [i]
    while todo:
        a = todo.pop()
        for b in adj[a]:
            if b not in seen:
                seen.add(b)
                todo.append(b)
    return len(seen)


def count(dim, n, density, eps, rcrit, seed, transient, collisions, thermostat_every):
    phi = density * (math.pi / 4 if dim == 2 else math.pi / 6)
    st = random_state(dim, n, phi, seed=seed, rcrit=rcrit)
    sim = Simulation(st, model="squarewell", eloss=eps, rcrit=rcrit, thermostat="rescale",
                     thermostat_every=thermostat_every, log_events=True)
    sim.run(collisions=transient)
    sim.event_log(clear=True)
    adj = defaultdict(set)
    pairs, _, _ = sim.bonds()
    for a, b in pairs:
        adj[int(a)].add(int(b))
        adj[int(b)].add(int(a))
    by_size = defaultdict(int)
    captures = 0
    done = 0
    while done < collisions:
        step = min(20000, collisions - done)
        sim.run(collisions=step)
        done += step
        log = sim.event_log(clear=True)
        for kind, i, j in zip(log["kind"], log["i"], log["j"], strict=True):
            i, j = int(i), int(j)
            if kind == "capture":
                adj[i].add(j)
                adj[j].add(i)
                captures += 1
            elif kind == "rupture":
                adj[i].discard(j)
                adj[j].discard(i)
            if kind in ("core", "capture"):
                by_size[cluster_size(adj, i)] += 1
    return {"dim": dim, "n": n, "density": density, "eloss_over_t": eps, "rcrit": rcrit,
            "seed": seed, "collisions": collisions, "captures": captures,
            "by_size": {str(k): v for k, v in sorted(by_size.items())}}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--density", type=float, nargs="+", default=[0.001])
    ap.add_argument("--eloss-over-t", type=float, nargs="+", default=[0.3])
    ap.add_argument("--rcrit", type=float, default=1.1)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--transient", type=int, default=10000)
    ap.add_argument("--collisions", type=int, default=100000)
    ap.add_argument("--thermostat-every", type=int, default=25)
    a = ap.parse_args()
    for eps in a.eloss_over_t:
        for d in a.density:
            for s in a.seeds:
                print(json.dumps(count(a.dim, a.n, d, eps, a.rcrit, s, a.transient,
                                       a.collisions, a.thermostat_every)), flush=True)


if __name__ == "__main__":
    main()
