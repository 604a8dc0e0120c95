"""Where the KS entropy comes from: h split by event class (docs/tangent.md, "Where h
comes from"), wet square-well disks against the dry gas.

One run = one (E_loss/T, n sigma^2, N, thermostat, seed) point: ``lyapunov_spectrum(...,
h_by_event=True)`` with k tangent vectors (default D N, which hold the positive
exponents of the thermostatted gas), r_crit = 1.1 sigma (``--rcrit``), kicks every N/4
collisions.
E_loss/T = 0 is the dry gas (model 'dry').  Prints one JSON line: the split in units of
N nu_enc (h/(N nu_enc) = sum of the parts), block errors, the bookkeeping check.

Usage:
  python benchmarks/h_by_event.py EPS NSIGMA2 [--n 100] [--seed 1] [--collisions 20000]
      [--transient 5000] [--thermostat rescale|andersen|none] [--k K] [--temperature T]
      [--rcrit R]
      >> out.jsonl
  python benchmarks/h_by_event.py --table out.jsonl
      seed means (error: the larger of the seed scatter / sqrt(seeds) and the combined
      block errors), and wet - dry per class at the same density and thermostat.
"""
import argparse
import json
import math
import sys
import time
from collections import defaultdict

import numpy as np

from wetgas.sim.initial import random_state
from wetgas.tangent.spectrum import lyapunov_spectrum

RCRIT = 1.1
#: Groups of classes: what happens to free grains, to bound pairs, to larger clusters
#: (a flight and the contacts next to it trade shares when the metric changes; the
#: groups keep them together: docs/tangent.md)
GROUPS = {"free": ("core_free", "capture", "third_body", "flight_free"),
          "pairs": ("core_bridge_2", "reflection_2", "flight_bridge_2"),
          "clusters": ("core_bridge_3", "core_bridge_4plus", "reflection_3",
                       "reflection_4plus", "flight_bridge_3", "flight_bridge_4plus"),
          "rupture": ("rupture",), "kick": ("kick",)}


def run(a):
    phi = a.nsigma2 * math.pi / 4.0
    wet = a.eps > 0
    st = random_state(2, a.n, phi, seed=a.seed, rcrit=a.rcrit if wet else 1.0,
                      temperature=a.temperature)
    k = a.k or 2 * a.n  # D N
    kw = ({"model": "squarewell", "eloss": a.eps * a.temperature, "rcrit": a.rcrit} if wet
          else {"model": "dry"})
    t0 = time.time()
    r = lyapunov_spectrum(st, collisions=a.collisions, transient=a.transient, blocks=8,
                          thermostat=False if a.thermostat == "none" else a.thermostat,
                          seed=a.seed, k=k, h_by_event=True, **kw)
    norm = a.n * r.encounter_frequency
    lam = r.exponents
    return {"eps": a.eps, "nsigma2": a.nsigma2, "n": a.n, "seed": a.seed,
            "thermostat": a.thermostat, "k": k, "temperature": a.temperature,
            "rcrit": a.rcrit if wet else None,
            "collisions": a.collisions,
            "h": r.ks_entropy, "h_err": r.ks_error, "nu_enc": r.encounter_frequency,
            "h_enc": r.h_per_encounter, "h_enc_err": r.h_per_encounter_error,
            "parts": {c: v / norm for c, v in r.h_by_event.items()},
            "parts_err": {c: v / norm for c, v in r.h_by_event_error.items()},
            "check": r.h_by_event_check,
            "sum_rel_error": abs(sum(r.h_by_event.values()) - r.ks_entropy) / r.ks_entropy,
            "smallest_exponent": float(lam[np.isfinite(lam)][-1]),
            "counts": r.counts, "events": r.events, "wall_s": time.time() - t0}


def _mean(rows, get, get_err):
    x = np.array([get(r) for r in rows])
    e = np.array([get_err(r) for r in rows])
    n = len(x)
    scatter = x.std(ddof=1) / math.sqrt(n) if n > 1 else 0.0
    return float(x.mean()), float(max(scatter, math.sqrt(np.sum(e**2)) / n))


def _pm(v):
    return f"{v[0]:.3f} +- {v[1]:.3f}"


def table(path):
    groups = defaultdict(list)
    with open(path) as fh:
        for line in fh:
            r = json.loads(line)
            th = r["thermostat"] + ("" if r.get("temperature", 1.0) == 1.0
                                    else f", T = {r['temperature']:g}")
            th += "" if r.get("rcrit") in (None, RCRIT) else f", r_crit = {r['rcrit']:g}"
            groups[(th, r["nsigma2"], r["eps"], r["n"])].append(r)
    classes = list(next(iter(groups.values()))[0]["parts"])  # the file's class set
    if any(list(r["parts"]) != classes for rows in groups.values() for r in rows):
        raise SystemExit(f"{path}: rows from code with different classes; split the file")
    means = {}
    for key, rows in sorted(groups.items()):
        m = {"h_enc": _mean(rows, lambda r: r["h_enc"], lambda r: r["h_enc_err"]),
             "seeds": len(rows),
             "cores_per_capture": float(np.mean([
                 (r["counts"]["core"] + r["counts"]["capture"])
                 / max(1, r["counts"]["capture" if r["eps"] > 0 else "core"])
                 for r in rows])),
             "sum_rel_error": max(r["sum_rel_error"] for r in rows),
             "max_qr_mismatch": max(r["check"]["max_qr_mismatch"] for r in rows)}
        for c in classes:
            m[c] = _mean(rows, lambda r, c=c: r["parts"][c], lambda r, c=c: r["parts_err"][c])
        if set(sum(GROUPS.values(), ())) <= set(classes):
            for g, members in GROUPS.items():  # block errors of a group: not summed in
                m[g] = _mean(rows, lambda r, ms=members: sum(r["parts"][c] for c in ms),
                             lambda r, ms=members: math.sqrt(sum(r["parts_err"][c] ** 2
                                                                 for c in ms)))
        means[key] = m
    shown = [c for c in classes
             if any(abs(m[c][0]) > 0 for m in means.values())]
    head = ["thermostat", "n s^2", "E/T", "N", "seeds", "cores/capt", "h/(N nu_enc)"] + shown
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for key, m in means.items():
        cells = [key[0], f"{key[1]:g}", f"{key[2]:g}", str(key[3]), str(m["seeds"]),
                 f"{m['cores_per_capture']:.3g}", _pm(m["h_enc"])]
        cells += [_pm(m[c]) for c in shown]
        print("| " + " | ".join(cells) + " |")
    print()
    print("wet - dry, per class (same thermostat, density, N):")
    print("| " + " | ".join(head[:4] + ["h/(N nu_enc)"] + shown) + " |")
    print("|" + "---|" * (5 + len(shown)))
    for key, m in means.items():
        dry = means.get((key[0], key[1], 0.0, key[3]))
        if key[2] == 0 or dry is None:
            continue
        cells = [key[0], f"{key[1]:g}", f"{key[2]:g}", str(key[3])]
        for c in ["h_enc"] + shown:
            d, e = m[c][0] - dry[c][0], math.hypot(m[c][1], dry[c][1])
            cells.append(f"{d:+.3f} +- {e:.3f}")
        print("| " + " | ".join(cells) + " |")
    if all(g in m for m in means.values() for g in GROUPS):
        print()
        print("groups (free grains: encounters and free flights; bound pairs; clusters of "
              "3 or more), wet - dry:")
        print("| " + " | ".join(head[:4] + ["h/(N nu_enc)", "dry"] + list(GROUPS)) + " |")
        print("|" + "---|" * (6 + len(GROUPS)))
        for key, m in means.items():
            dry = means.get((key[0], key[1], 0.0, key[3]))
            if key[2] == 0 or dry is None:
                continue
            cells = [key[0], f"{key[1]:g}", f"{key[2]:g}", str(key[3]), _pm(m["h_enc"]),
                     _pm(dry["h_enc"])]
            for g in GROUPS:
                d, e = m[g][0] - dry[g][0], math.hypot(m[g][1], dry[g][1])
                cells.append(f"{d:+.3f} +- {e:.3f}")
            print("| " + " | ".join(cells) + " |")
    print()
    rel = max(m["sum_rel_error"] for m in means.values())
    qr = max(m["max_qr_mismatch"] for m in means.values())
    print(f"bookkeeping: largest |sum of parts - h| / h = {rel:.1e}, largest QR mismatch "
          f"{qr:.1e} nats")


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--table":
        table(sys.argv[2])
        return
    p = argparse.ArgumentParser()
    p.add_argument("eps", type=float)
    p.add_argument("nsigma2", type=float)
    p.add_argument("--n", type=int, default=100)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--collisions", type=int, default=20000)
    p.add_argument("--transient", type=int, default=5000)
    p.add_argument("--thermostat", default="rescale", choices=("rescale", "andersen", "none"))
    p.add_argument("--k", type=int, default=None)
    p.add_argument("--rcrit", type=float, default=RCRIT)
    p.add_argument("--temperature", type=float, default=1.0,
                   help="T (E_loss = EPS T): the same gas in another velocity unit, so "
                   "another metric of tangent space (dq, dv)")
    print(json.dumps(run(p.parse_args())), flush=True)


if __name__ == "__main__":
    main()
