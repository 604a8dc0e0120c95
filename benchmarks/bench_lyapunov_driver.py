"""What the ``wetgas lyapunov`` driver costs on top of the tangent stepper.

Runs the same configuration three ways, alternated pair by pair (the machine is shared:
only ratios within a pair are trustworthy): ``lyapunov_spectrum`` on a state built by
hand (the one-call API), ``run_lyapunov`` without files, and ``run_lyapunov`` with an
output directory and a checkpoint every ``--checkpoint-every`` collisions.  Checks that
all three give bitwise the same exponents, and prints one JSON record per repetition
and a summary (median ratios).

Usage:  python benchmarks/bench_lyapunov_driver.py [--n 64 --density 0.05
        --collisions 50000 --checkpoint-every 5000 --repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time

from wetgas.runs.config import LyapunovConfig, unit_volume
from wetgas.runs.lyapunov import run_lyapunov
from wetgas.sim.initial import random_state
from wetgas.tangent.spectrum import lyapunov_spectrum


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dim", type=int, default=2)
    p.add_argument("--n", type=int, default=64)
    p.add_argument("--density", type=float, default=0.05)
    p.add_argument("--collisions", type=int, default=50000)
    p.add_argument("--checkpoint-every", type=int, default=5000)
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args()
    d = {"dim": args.dim, "n": args.n, "density": args.density, "model": "dry",
         "temperature": 1.0, "seed": 1,
         "lyapunov": {"transient": 0, "collisions": args.collisions}}
    cfg = LyapunovConfig.from_dict(d)
    ratios_plain, ratios_files = [], []
    for rep in range(args.repeat):
        t0 = time.perf_counter()
        st = random_state(args.dim, args.n, args.density * unit_volume(args.dim), seed=1)
        ref = lyapunov_spectrum(st, model="dry", collisions=args.collisions, seed=1)
        t_api = time.perf_counter() - t0
        t0 = time.perf_counter()
        plain = run_lyapunov(cfg)
        t_plain = time.perf_counter() - t0
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            files = run_lyapunov(cfg, out=os.path.join(tmp, "run"),
                                 checkpoint_every=args.checkpoint_every)
            t_files = time.perf_counter() - t0
            size = os.path.getsize(os.path.join(tmp, "run", "checkpoint.ckpt.npz"))
        same = plain["exponents"] == files["exponents"] == ref.exponents.tolist()
        ratios_plain.append(t_plain / t_api)
        ratios_files.append(t_files / t_api)
        print(json.dumps({"repeat": rep, "api_s": t_api, "driver_s": t_plain,
                          "driver_files_s": t_files, "checkpoint_bytes": size,
                          "bitwise_equal": same}))
    print(json.dumps({"n": args.n, "dim": args.dim, "density": args.density,
                      "collisions": args.collisions, "k": 2 * args.dim * args.n,
                      "checkpoint_every": args.checkpoint_every,
                      "median_driver_over_api": statistics.median(ratios_plain),
                      "median_driver_files_over_api": statistics.median(ratios_files),
                      "load": os.getloadavg()}))


if __name__ == "__main__":
    main()
