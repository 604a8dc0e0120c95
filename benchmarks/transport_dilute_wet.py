"""The dilute wet gas measured (wetgas transport) beside the kinetic theory of the wet Kac
process (docs/transport.md section 7, "The kinetic thermal conductivity"): 2-D square
well, N = 64, T0 = 1, the rescaling thermostat every N collisions, r_crit = 1.1,
n sigma^2 = 0.005 and 0.01, E_loss/T = 0, 0.1, 0.2, seed 1, and seed 2 at 0.01 (``RUNS``).

Transport: 20 000 warm-up + 2e6 to 8e6 collisions, 100 lags (t_max = 50 Enskog mean free
times, the fit window [25, 50]: the default 200 lags doubles the window and the noise of
eta and kappa at no gain here).

Usage::

    python benchmarks/transport_dilute_wet.py run DIR   # the runs (skips finished ones)
    python benchmarks/transport_dilute_wet.py gather DIR \
        --out docs/data/transport_dilute_wet_2d.json
    python benchmarks/transport_dilute_wet.py table docs/data/transport_dilute_wet_2d.json

``gather`` keeps every run's D, eta, kappa (block errors), T, bound pairs and largest
cluster, each coefficient divided by sqrt(T/T0) (T the run's mean temperature), and per
E_loss/T the runs of both densities and seeds pooled: each run's ratio to the dry run of
the same density and seed, and their inverse-variance mean with its error (three runs
give no useful scatter).  At the Boltzmann level the ratios do not depend on the density,
so the two densities are one state up to O(n sigma^2) = 1 %.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

N, T0, EVERY, RCRIT = 64, 1.0, 64, 1.1
EPS = (0.0, 0.1, 0.2)
#: (n sigma^2, E_loss/T, seed, measured collisions).  A bound pair's own cores count as
#: collisions, and at these densities they outnumber the encounters: 2e6 collisions cover
#: 1/8 (E/T = 0.1) and 1/28 (0.2) of the dry run's time at n sigma^2 = 0.005, so the
#: second seeds at 0.01 run longer
RUNS = ((0.005, 0.0, 1, 2_000_000), (0.005, 0.1, 1, 2_000_000), (0.005, 0.2, 1, 2_000_000),
        (0.01, 0.0, 1, 2_000_000), (0.01, 0.1, 1, 2_000_000), (0.01, 0.2, 1, 2_000_000),
        (0.01, 0.0, 2, 2_000_000), (0.01, 0.1, 2, 6_000_000), (0.01, 0.2, 2, 8_000_000))
TRANSPORT = ("--warmup", "20000", "--lags", "100")
QUANTITIES = ("self_diffusion", "shear_viscosity", "thermal_conductivity")


def tag(density, eps, seed):
    return f"d{density:g}_e{eps:g}_s{seed}"


def command(density, eps, seed, collisions):
    gas = ["--dim", "2", "--n", str(N), "--density", f"{density:g}", "--temperature",
           f"{T0:g}", "--thermostat", "rescale", "--thermostat-every", str(EVERY)]
    gas += (["--model", "dry"] if eps == 0 else
            ["--model", "minimal", "--eloss", f"{eps * T0:g}", "--rcrit", f"{RCRIT:g}"])
    return ["wetgas", "transport", *gas, *TRANSPORT, "--collisions", str(collisions),
            "--seed", str(seed), "--json"]


def run(directory: Path) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    for density, eps, seed, coll in RUNS:
        out = directory / f"T_{tag(density, eps, seed)}.json"
        if out.exists() and out.stat().st_size:
            continue
        res = subprocess.run(command(density, eps, seed, coll), capture_output=True,
                             text=True, check=True)
        out.write_text(res.stdout)
        print(f"done {out.name}", flush=True)


def _record(directory, density, eps, seed):
    tr = json.loads((directory / f"T_{tag(density, eps, seed)}.json").read_text())
    scale = 1.0 / math.sqrt(tr["temperature"] / T0)
    rec = {"density": density, "eloss_over_t": eps, "rcrit": RCRIT, "seed": seed,
           "temperature": tr["temperature"], "scale": scale}
    for q in QUANTITIES:
        rec[q], rec[q + "_error"] = tr[q] * scale, tr[q + "_error"] * scale
    for k in ("collisions", "events", "time", "bound_pairs", "largest_cluster_fraction",
              "compressibility_factor", "replay_mismatch", "wall_s"):
        rec[k] = tr.get(k)
    return rec


def pooled(runs):
    """Per E_loss/T: every run's ratio to the dry run of its density and seed, pooled."""
    out = []
    for eps in EPS:
        st = {"eloss_over_t": eps,
              "largest_cluster_fraction_max": max(r["largest_cluster_fraction"]
                                                  for r in runs if r["eloss_over_t"] == eps)}
        for q in QUANTITIES:
            qs, es = [], []
            for r in runs:
                if r["eloss_over_t"] != eps:
                    continue
                d = next(x for x in runs if x["eloss_over_t"] == 0 and x["seed"] == r["seed"]
                         and x["density"] == r["density"])
                v = r[q] / d[q]
                qs.append(v)
                es.append(0.0 if r is d else v * math.hypot(r[q + "_error"] / r[q],
                                                            d[q + "_error"] / d[q]))
            if eps == 0:
                st[q + "_ratio"], st[q + "_ratio_error"] = 1.0, 0.0
                continue
            w = 1.0 / np.array(es) ** 2
            st[q + "_ratio"] = float(np.sum(w * np.array(qs)) / np.sum(w))
            st[q + "_ratio_error"] = float(1.0 / math.sqrt(np.sum(w)))
            st[q + "_ratio_chi2"] = float(np.sum(w * (np.array(qs) - st[q + "_ratio"]) ** 2))
            st[q + "_runs"] = len(qs)
        out.append(st)
    return out


def gather(directory: Path) -> dict:
    runs = [_record(directory, d, e, s) for d, e, s, _ in RUNS]
    return {
        "what": ("wetgas transport of the dilute thermostatted 2-D square-well gas: every "
                 "run's D, eta, kappa with block errors, and per E_loss/T the wet / dry "
                 "ratios pooled over both densities and seeds (docs/transport.md section 7; "
                 "made by benchmarks/transport_dilute_wet.py gather)"),
        "units": "sigma = m = k_B = 1, T0 = 1",
        "temperature_scaling": "every coefficient divided by sqrt(T/T0), T the run's mean",
        "error_of_a_ratio": ("each run's ratio to the dry run of its density and seed, "
                             "block errors combined; pooled by the inverse-variance mean, "
                             "with its chi2 over the runs"),
        "params": {"dim": 2, "n": N, "temperature": T0, "thermostat": "rescale",
                   "thermostat_every": EVERY, "rcrit": RCRIT,
                   "model": "minimal (dry at E_loss/T = 0)",
                   "transport": " ".join(TRANSPORT),
                   "runs": [list(r) for r in RUNS]},
        "example_command": " ".join(command(*RUNS[4])),
        "runs": runs,
        "pooled": pooled(runs),
    }


def table(data: dict) -> str:
    rows = ["| n sigma^2 | E/T | seed | D | eta | kappa | T | bound pairs | largest cluster |",
            "|---|---|---|---|---|---|---|---|---|"]
    for r in data["runs"]:
        rows.append(f"| {r['density']:g} | {r['eloss_over_t']:g} | {r['seed']} | "
                    + " | ".join(f"{r[q]:.4g} ± {r[q + '_error']:.2g}" for q in QUANTITIES)
                    + f" | {r['temperature']:.3f} | {r['bound_pairs']} | "
                    f"{r['largest_cluster_fraction'] * N:.0f}/{N} |")
    rows += ["", "| E/T | D / dry | eta / dry | kappa / dry |", "|---|---|---|---|"]
    for s in data["pooled"]:
        if s["eloss_over_t"]:
            rows.append(f"| {s['eloss_over_t']:g} | " + " | ".join(
                f"{s[q + '_ratio']:.3f} ± {s[q + '_ratio_error']:.3f}" for q in QUANTITIES)
                + " |")
    return "\n".join(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("run").add_argument("dir", type=Path)
    g = sub.add_parser("gather")
    g.add_argument("dir", type=Path)
    g.add_argument("--out", type=Path, required=True)
    sub.add_parser("table").add_argument("file", type=Path)
    a = ap.parse_args(argv)
    if a.cmd == "run":
        run(a.dir)
    elif a.cmd == "gather":
        from wetgas.io.atomic import atomic_write

        with atomic_write(a.out) as fh:
            fh.write((json.dumps(gather(a.dir), indent=1) + "\n").encode())
    else:
        print(table(json.loads(a.file.read_text())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
