"""Benchmarks of the sweep machinery (numbers go to docs/performance.md, "Sweeps").

Usage::

    python benchmarks/bench_sweep.py throughput --tasks 16 --workers 2 --collisions 200000
    python benchmarks/bench_sweep.py overhead --tasks 200 --workers 2

``throughput``: the same sweep of equal simulate tasks (one configuration, different
seeds) serially in this process and on a warm dask LocalCluster of W single-threaded
workers, alternated pair by pair for ``--rounds`` rounds (the speed-up of a round is
serial wall / dask wall, with the CPU seconds each used); then once cold (cluster start
included) on dask and on a process pool.

``overhead``: near-empty tasks (N = 2, one collision) through the whole machinery -- the
submission, the run, the result's transfer, the driver's atomic netCDF write -- minus
the bare run time of the same tasks (``run_task`` in this process): the cost per task
that the sweep adds, serially and on the warm cluster.

Every line printed is one JSON record with the machine load (``os.getloadavg``) before
and after.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path


def _load():
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:
        return None


def _sweep(tasks: int, collisions: int, n: int, density: float):
    from wetgas.sweep import parse_sweep

    return parse_sweep(f"""
command = "simulate"
[base]
dim = 2
n = {n}
density = {density}
model = "minimal"
eloss = 0.1
rcrit = 1.1
temperature = 1.0
thermostat = true
collisions = {collisions}
[sweep]
seeds = {tasks}
""")


def _timed(spec, store, **kw) -> float:
    from wetgas.sweep import run_sweep

    t0 = time.perf_counter()
    counts = run_sweep(spec, store, **kw)
    wall = time.perf_counter() - t0
    assert counts["done"] == len(spec.tasks), counts
    return wall


def _warm_workers(client, spec) -> None:
    """Load the numba kernels in every worker (client.run reaches each one)."""
    from wetgas.sweep.tasks import run_task

    task = next(iter(spec.tasks.values()))
    client.run(run_task, "simulate", task.config, task.hash)


def _cpu(client) -> float:
    return sum(client.run(time.process_time).values())


def throughput(args) -> dict:
    from wetgas.sweep.executors import open_executor

    spec = _sweep(args.tasks, args.collisions, args.n, args.density)
    warm = _sweep(args.workers, 1000, args.n, args.density)
    load0 = _load()
    rounds = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        _timed(warm, d / "warm-serial")  # numba kernels loaded in this process
        t0 = time.perf_counter()
        with open_executor("dask", workers=args.workers) as client:
            started = time.perf_counter() - t0
            _warm_workers(client, warm)  # and in every worker
            # serial and dask alternated, pair by pair: on a shared machine the load
            # drifts between runs, only the ratio within a pair is trustworthy
            for r in range(args.rounds):
                one = {}
                for mode in (("serial", "dask") if r % 2 == 0 else ("dask", "serial")):
                    c0 = time.process_time() if mode == "serial" else _cpu(client)
                    wall = _timed(spec, d / f"{mode}{r}",
                                  executor=client if mode == "dask" else "serial")
                    c1 = time.process_time() if mode == "serial" else _cpu(client)
                    one[f"{mode}_s"] = round(wall, 2)
                    one[f"{mode}_cpu_s"] = round(c1 - c0, 2)
                one["speedup"] = round(one["serial_s"] / one["dask_s"], 3)
                one["load"] = _load()
                rounds.append(one)
        dask_cold = _timed(spec, d / "dask-cold", executor="dask", workers=args.workers)
        pool = _timed(spec, d / "pool", executor="processes", workers=args.workers)
    serial = min(r["serial_s"] for r in rounds)
    return {"bench": "throughput", "tasks": args.tasks, "workers": args.workers,
            "n": args.n, "density": args.density, "collisions": args.collisions,
            "rounds": rounds,
            "speedup_median": sorted(r["speedup"] for r in rounds)[len(rounds) // 2],
            "task_s": round(serial / args.tasks, 3), "cluster_start_s": round(started, 2),
            "dask_cold_s": round(dask_cold, 2), "processes_cold_s": round(pool, 2),
            "speedup_dask_cold_vs_best_serial": round(serial / dask_cold, 3),
            "speedup_processes_cold_vs_best_serial": round(serial / pool, 3),
            "load_before": load0, "load_after": _load(), "cpus": os.cpu_count(),
            "machine": platform.processor() or platform.machine()}


def overhead(args) -> dict:
    from wetgas.sweep.executors import open_executor
    from wetgas.sweep.tasks import run_task

    spec = _sweep(args.tasks, 1, 2, 0.01)
    load0 = _load()
    tasks = list(spec.tasks.values())
    run_task("simulate", tasks[0].config, tasks[0].hash)  # warm
    t0 = time.perf_counter()
    for t in tasks:
        run_task("simulate", t.config, t.hash)
    bare = (time.perf_counter() - t0) / len(tasks)
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        serial = _timed(spec, d / "serial") / len(tasks)
        with open_executor("dask", workers=args.workers) as client:
            _warm_workers(client, spec)
            dask = _timed(spec, d / "dask", executor=client) / len(tasks)
    return {"bench": "overhead", "tasks": len(tasks), "workers": args.workers,
            "bare_task_ms": round(1e3 * bare, 2),
            "serial_per_task_ms": round(1e3 * serial, 2),
            "serial_overhead_ms": round(1e3 * (serial - bare), 2),
            "dask_per_task_ms": round(1e3 * dask, 2),
            "dask_overhead_ms": round(1e3 * (dask - bare / args.workers), 2),
            "load_before": load0, "load_after": _load()}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="bench", required=True)
    t = sub.add_parser("throughput")
    t.add_argument("--tasks", type=int, default=16)
    t.add_argument("--workers", type=int, default=2)
    t.add_argument("--collisions", type=int, default=200_000)
    t.add_argument("--n", type=int, default=100)
    t.add_argument("--density", type=float, default=0.05)
    t.add_argument("--rounds", type=int, default=3)
    o = sub.add_parser("overhead")
    o.add_argument("--tasks", type=int, default=200)
    o.add_argument("--workers", type=int, default=2)
    args = p.parse_args()
    print(json.dumps(throughput(args) if args.bench == "throughput" else overhead(args)),
          flush=True)


if __name__ == "__main__":
    main()
