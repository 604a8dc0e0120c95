"""Transport of the wet Kac process against the dilute theory and the EDMD gas
(docs/transport.md section 7): one JSON line per run of
:func:`wetgas.analysis.kac_transport.kac_self_diffusion`.

A run is (dim, density, E_loss/T0, r_crit, N, shadow, binding, seed); the process never
repeats a pair at once (repeat_pairs=False), kicks every N collisions as the EDMD runs do,
and D is divided by sqrt(T_mean / T0) as theirs is.  ``--grid main`` is the table of
section 7 (docs/data/kac_transport.jsonl), ``--grid extra`` the r_crit, density, N and
binding checks.

``--table FILE`` prints the wet / dry ratios of a file's runs (the dry run of the same
dim, density, N, shadow and seed; errors combined in quadrature, seeds pooled by their
inverse-variance mean) beside the dilute theory's order-2 ratio, with and without the
thermostat factor T/(nu_D - zeta/2) over T/nu_D at first Sonine order.

Usage::

    python benchmarks/kac_transport.py --grid main >> docs/data/kac_transport.jsonl
    python benchmarks/kac_transport.py --grid extra >> docs/data/kac_transport.jsonl
    python benchmarks/kac_transport.py --table docs/data/kac_transport.jsonl
    python benchmarks/kac_transport.py --grid kappa-dry >> docs/data/kac_kappa.jsonl
    python benchmarks/kac_transport.py --grid kappa-wet >> docs/data/kac_kappa.jsonl
    python benchmarks/kac_transport.py --extrapolate docs/data/kac_kappa.jsonl
    python benchmarks/kac_transport.py --kappa-table docs/data/kac_kappa.jsonl
    python benchmarks/kac_transport.py --static-moment

``--grid kappa-dry`` runs the dry process at N = 32, 64, 128 for the 1 / N extrapolation
of kappa (and eta) to the Boltzmann value, ``--grid kappa-wet`` the wet states of the
dilute EDMD runs (benchmarks/transport_dilute_wet.py) and of docs/transport.md section 5,
``--grid kappa-window`` those at nσ² = 0.01 in the EDMD runs' window, ``--grid
kappa-tail`` the same with 384 lags (the running kappa(t) of every 8th lag kept).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import defaultdict

from wetgas.analysis.kac_transport import kac_self_diffusion
from wetgas.theory.transport import dilute

MAIN = ([(3, 0.02, e, 1.1, 256, s, True, 1_000_000) for e in (0.0, 0.05, 0.1, 0.2)
         for s in (True, False)]
        + [(2, 0.05, e, 1.1, 256, s, True, 800_000) for e in (0.0, 0.05, 0.1, 0.15, 0.2)
           for s in (True, False)])
EXTRA = ([(2, 0.05, 0.15, rc, 256, True, True, 800_000) for rc in (1.05, 1.2)]
         + [(2, 0.02, e, 1.1, 256, True, True, 800_000) for e in (0.0, 0.15)]
         + [(2, 0.05, e, 1.1, 64, True, True, 800_000) for e in (0.0, 0.1, 0.15)]
         + [(2, 0.05, e, 1.1, 256, True, False, 800_000) for e in (0.1, 0.15)]
         + [(3, 0.02, e, 1.1, 256, True, False, 1_000_000) for e in (0.1, 0.2)])
#: the dry process' kappa (and eta) at N = 32, 64, 128 for the 1/N extrapolation to the
#: Boltzmann value (lags 64: the window [8, 16] mean free times, as the D test's)
KAPPA_DRY = [(d, 0.01, 0.0, 1.1, n, True, True, c, 64)
             for d in (2, 3) for n, c in ((32, 4_000_000), (64, 8_000_000),
                                          (128, 16_000_000))]
#: the kinetic kappa of the dilute 2-D states measured by benchmarks/transport_dilute_wet.py
#: (N = 64 as the EDMD runs, n sigma^2 = 0.01), and of docs/data/transport_chaos_2d.json's
KAPPA_WET = ([(2, 0.01, e, 1.1, 64, True, True, 8_000_000) for e in (0.0, 0.1, 0.2)]
             + [(2, 0.05, e, 1.1, 64, True, True, 8_000_000) for e in (0.0, 0.1, 0.15)])
#: the states of benchmarks/transport_dilute_wet.py in its window: 200 lags of a quarter
#: mean free time, [25, 50] mean free times, as the EDMD runs' [25, 50] Enskog times
#: (at E/T = 0.2 the kinetic kappa(t) still rises through every window: section 7)
KAPPA_WINDOW = [(2, 0.01, e, 1.1, 64, True, True, 8_000_000, 200) for e in (0.0, 0.1, 0.2)]
#: the same with 384 lags ([48, 96] mean free times), for the running kappa(t) of the
#: tail (seed 1; E/T = 0.2 also seed 2)
KAPPA_TAIL = [(2, 0.01, e, 1.1, 64, True, True, 8_000_000, 384) for e in (0.0, 0.1, 0.2)]
GRIDS = {"main": MAIN, "extra": EXTRA, "kappa-dry": KAPPA_DRY, "kappa-wet": KAPPA_WET,
         "kappa-window": KAPPA_WINDOW, "kappa-tail": KAPPA_TAIL}
#: mean free times per unit time at T0 = 1 (the default sample is a quarter of one)
MFT_SAMPLES = 4


def theory_ratio(dim, eps, rcrit):
    """Dilute theory's D_wet / D_dry: order 2, and order 2 times the thermostat factor."""
    wet, dry = dilute(dim, eps, rcrit), dilute(dim, 0.0)
    base = wet["self_diffusion"] / dry["self_diffusion"]
    return base, base * (wet["rescale_thermostat"]["self_diffusion"]
                         / wet["first_sonine"]["self_diffusion"])


def table(path):
    runs = [json.loads(line) for line in open(path)]
    key = ("dim", "density", "n", "shielding", "seed")
    dry = {tuple(r[k] for k in key): r for r in runs if r["eloss"] == 0.0}
    pooled = defaultdict(list)
    for r in runs:
        d = dry.get(tuple(r[k] for k in key))
        if r["eloss"] == 0.0 or d is None:
            continue
        q = r["self_diffusion"] / d["self_diffusion"]
        e = q * math.hypot(r["self_diffusion_error"] / r["self_diffusion"],
                           d["self_diffusion_error"] / d["self_diffusion"])
        pooled[(r["dim"], r["density"], r["eloss"], r["rcrit"], r["n"], r["shielding"],
                r["binding"])].append((q, e, r["bridged_time_fraction"],
                                       r["reflections_per_capture"]))
    print("| D | n sigma^D | E/T | r_crit | N | shadow | binding | D / D_dry (kinetic) "
          "| seeds | theory order 2 | x thermostat | bridged time | reflections/capture |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for k in sorted(pooled):
        v = pooled[k]
        w = [1 / e ** 2 for _, e, _, _ in v]
        q = sum(wi * qi for wi, (qi, _, _, _) in zip(w, v, strict=True)) / sum(w)
        e = 1 / math.sqrt(sum(w))
        t0, t1 = theory_ratio(k[0], k[2], k[3])
        print(f"| {k[0]} | {k[1]} | {k[2]} | {k[3]} | {k[4]} | {'yes' if k[5] else 'no'} | "
              f"{'yes' if k[6] else 'no'} | {q:.4f} ± {e:.4f} | {len(v)} | {t0:.4f} | "
              f"{t1:.4f} | {sum(x[2] for x in v) / len(v):.3f} | "
              f"{sum(x[3] for x in v) / len(v):.2f} |")


def kappa_theory_ratio(dim, eps, rcrit):
    """Dilute theory's kappa_wet / kappa_dry: order 2, and order 2 times the first-Sonine
    thermostat factor nu_kappa / (nu_kappa - 3 zeta / 2), nu_kappa = (D + 2) n / (2 kappa_1)
    (a kick multiplies the heat current, cubic in v, by f^3: docs/transport.md section 7)."""
    wet, dry = dilute(dim, eps, rcrit), dilute(dim, 0.0)
    base = wet["thermal_conductivity"] / dry["thermal_conductivity"]
    k1 = wet["first_sonine"]["thermal_conductivity"]
    zeta = wet["zeta_over_nu"] * wet["collision_frequency"]
    return base, base / (1.0 - 3.0 * zeta * k1 / ((dim + 2) * wet["density"]))


def kappa_table(path):
    """eta, kappa and D of a file's wet runs over the dry run of the same dim, density, N,
    shadow, seed and lags (block errors combined), the seeds pooled by their
    inverse-variance mean, beside the dilute theory's kappa ratio."""
    runs = [json.loads(line) for line in open(path)]
    runs = [r for r in runs if "thermal_conductivity" in r]
    key = ("dim", "density", "n", "shielding", "seed", "lags")
    dry = {tuple(r[k] for k in key): r for r in runs if r["eloss"] == 0.0}
    qs = ("shear_viscosity", "thermal_conductivity", "self_diffusion")
    pooled = defaultdict(list)
    for r in runs:
        d = dry.get(tuple(r[k] for k in key))
        if r["eloss"] == 0.0 or d is None:
            continue
        cells = []
        for q in qs:
            v = r[q] / d[q]
            cells.append((v, v * math.hypot(r[q + "_error"] / r[q], d[q + "_error"] / d[q])))
        pooled[(r["dim"], r["density"], r["eloss"], r["rcrit"], r["n"], r["lags"])].append(
            (r["seed"], cells))
    print("| D | n sigma^D | E/T | N | lags | seeds | eta / dry | kappa / dry "
          "| kappa theory order 2 | x thermostat | D / dry |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for k in sorted(pooled):
        v = pooled[k]
        out = []
        for c in range(len(qs)):
            w = [1.0 / cells[c][1] ** 2 for _, cells in v]
            m = sum(wi * cells[c][0] for wi, (_, cells) in zip(w, v, strict=True)) / sum(w)
            out.append(f"{m:.3f} ± {1.0 / math.sqrt(sum(w)):.3f}")
        t0, t1 = kappa_theory_ratio(k[0], k[2], k[3])
        seeds = ", ".join(f"{sd}: {cells[1][0]:.3f} ± {cells[1][1]:.3f}" for sd, cells in v)
        print(f"| {k[0]} | {k[1]} | {k[2]} | {k[4]} | {k[5]} | {seeds} | {out[0]} | "
              f"{out[1]} | {t0:.3f} | {t1:.3f} | {out[2]} |")


def extrapolate(path):
    """The dry runs' (64 lags: ``--grid kappa-dry``) kappa and eta against 1 / N: the
    weighted straight line
    a (1 - c / N) in 1 / N (numpy.polyfit), its intercept a against Chapman–Enskog."""
    import numpy as np

    runs = [json.loads(line) for line in open(path)]
    for dim in (2, 3):
        rs = sorted((r for r in runs if r["dim"] == dim and r["eloss"] == 0.0
                     and r["lags"] == 64 and "thermal_conductivity" in r),
                    key=lambda r: r["n"])
        if len(rs) < 2:
            continue
        x = np.array([1.0 / r["n"] for r in rs])
        for q in ("thermal_conductivity", "shear_viscosity"):
            y = np.array([r[q] for r in rs])
            e = np.array([r[q + "_error"] for r in rs])
            (b, a), cov = np.polyfit(x, y, 1, w=1.0 / e, cov="unscaled")
            chi2 = float(np.sum(((y - (a + b * x)) / e) ** 2))
            ex = dilute(dim, 0.0, order=4)[q]
            first = dilute(dim, 0.0, order=1)[q]
            ea = math.sqrt(cov[1, 1])
            pts = ", ".join(f"N={r['n']}: {r[q]:.4f} ± {r[q + '_error']:.4f}" for r in rs)
            print(f"{dim}-D {q}: {pts}; N -> inf: {a:.4f} ± {ea:.4f} (c = {-b / a:.2f}, "
                  f"chi2 {chi2:.2f} for {len(rs) - 2}); exact (order 4) {ex:.4f} "
                  f"({(a - ex) / ea:+.1f} sigma), first Sonine {first:.4f} "
                  f"({(a - first) / ea:+.1f} sigma)")


def static_heat_moment(dim, n, samples=200_000, seed=0):
    """<J^E_x^2> / (N (D + 2) T^3 / 2) for velocities uniform on the shell of zero momentum
    and T = 2 K / (D (N - 1)) = 1 (the process' ensemble at fixed energy; 1 for
    independent Maxwellians), by Monte Carlo over ``samples`` grains' worth of states."""
    import numpy as np

    rng = np.random.default_rng(seed)
    v = rng.normal(size=(max(samples // n, 2), n, dim))
    v -= v.mean(axis=1, keepdims=True)
    v *= np.sqrt(dim * (n - 1) / np.sum(v * v, axis=(1, 2)))[:, None, None]
    J = np.sum(v * 0.5 * np.sum(v * v, axis=2)[:, :, None], axis=1)
    return float(np.mean(J ** 2) / n / ((dim + 2) / 2))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", choices=tuple(GRIDS), default="main")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--table", default=None, help="print the ratios of a JSONL file")
    ap.add_argument("--kappa-table", default=None, help="print the eta and kappa ratios "
                    "of a JSONL file")
    ap.add_argument("--extrapolate", default=None, help="print the dry kappa and eta of a "
                    "JSONL file extrapolated in 1 / N")
    ap.add_argument("--static-moment", action="store_true", help="print the static "
                    "<J^E_x^2> of a gas of fixed energy over the Maxwell value, N = 16-128")
    args = ap.parse_args(argv)
    if args.static_moment:
        for dim in (2, 3):
            print(f"{dim}-D:", ", ".join(f"N={n}: {static_heat_moment(dim, n, 4_000_000):.3f}"
                                         for n in (16, 32, 64, 128)))
        return
    if args.table is not None:
        table(args.table)
        return
    if args.kappa_table is not None:
        kappa_table(args.kappa_table)
        return
    if args.extrapolate is not None:
        extrapolate(args.extrapolate)
        return
    for dim, dens, eps, rc, n, shadow, binding, coll, *lags in GRIDS[args.grid]:
        t0 = time.time()
        r = kac_self_diffusion(dim, n, dens, eps, rc, collisions=coll, shielding=shadow,
                               binding=binding, kick_every=n, seed=args.seed,
                               lags=lags[0] if lags else 128)
        out = r.as_dict()
        if lags and lags[0] > 200:  # the tail: the window and every 8th lag of kappa(t)
            out["window_mft"] = [lags[0] / 2 / MFT_SAMPLES, lags[0] / MFT_SAMPLES]
            out["running_thermal_conductivity_every_8"] = (
                r.running_thermal_conductivity[7::8].tolist())
        out["wall_s"] = round(time.time() - t0, 1)
        print(json.dumps(out), flush=True)
        print(f"{dim}D n={dens} eps={eps} rc={rc} N={n} shadow={shadow} bind={binding}: "
              f"D = {r.self_diffusion:.4f} +- {r.self_diffusion_error:.4f}, "
              f"kappa = {r.thermal_conductivity:.4f} +- {r.thermal_conductivity_error:.4f} "
              f"({out['wall_s']} s)", file=sys.stderr, flush=True)


if __name__ == "__main__":
    main()
