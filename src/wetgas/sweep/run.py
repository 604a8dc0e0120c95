"""Run a sweep into its store: skip what is done, run the rest, record every outcome.

:func:`.run_sweep` is the function behind ``wetgas sweep run``.  It validates the sweep
(every task configuration) and the executor arguments, checks the store, starts the
executor, and only then creates the store; tasks whose result file exists are skipped
(a rerun of a complete sweep runs nothing; an interrupted one continues), failed tasks of
an earlier run are retried, each result is written by this process as it arrives (one
file per task, atomically), so a task that ran twice -- a worker lost after finishing, a
retry -- still leaves exactly one file.
"""

from __future__ import annotations

import os
import time

from wetgas.sweep.executors import check_executor, describe, open_executor, results
from wetgas.sweep.spec import SweepSpec, config_class, load_sweep
from wetgas.sweep.store import Store

__all__ = ["run_sweep", "status"]


def _spec(sweep) -> SweepSpec:
    return sweep if isinstance(sweep, SweepSpec) else load_sweep(sweep)


def run_sweep(sweep, store, *, executor="serial", workers: int | None = None,
              scheduler: str | None = None, progress=None) -> dict:
    """Run every task of a sweep that its store does not hold yet.

    Parameters
    ----------
    sweep : SweepSpec or path-like
        The sweep (:func:`~wetgas.sweep.load_sweep`) or its TOML file.
    store : path-like
        The store directory (created if absent or empty).
    executor : {'serial', 'processes', 'dask'} or Executor or distributed.Client
        See :mod:`wetgas.sweep.executors`.
    workers : int, optional
        Worker processes to start (``processes``, ``dask``; default the CPU count).
    scheduler : str, optional
        Address of a running dask scheduler (``executor='dask'``).
    progress : callable, optional
        ``progress(info)`` before the executor starts, after each task and, where the
        executor carries them (serial, dask), while tasks run: ``info`` has ``tasks``
        (distinct tasks of the sweep), ``skipped``, ``to_run``, ``done``, ``failed`` (of
        this run), ``elapsed_s``, ``eta_s`` (None until a task finished or reported;
        running tasks count with their fraction), ``executor`` (what runs the tasks, in
        words), ``running`` ({hash: the newest message of each running task that
        reported one: ``phase``, ``done``, ``total``, ``fraction``}), and ``last`` (the
        result dict of the task just finished, absent at the start and in the updates
        of running tasks; those have ``running`` non-empty); in the reports before the
        executor starts, ``unreadable``: {path: why} of the task files that cannot be
        read (truncated, damaged), whose tasks are run again.

    Returns
    -------
    dict
        ``tasks``, ``done`` (finished in this run), ``skipped`` (finished before) and
        ``failed`` (failed in this run; their errors are in the store's ``failed/``).

    Raises
    ------
    SweepError
        Bad sweep, executor arguments, store (another sweep's, not a store), or a
        scheduler that does not answer -- all before anything is written.
    """
    spec = _spec(sweep)
    check_executor(executor, workers, scheduler)
    Store.check(store, spec)
    cls = config_class(spec.command)
    st = Store(store)
    finished, broken = st.scan() if st.meta_path.exists() else (set(), {})
    todo = [t for h, t in spec.tasks.items() if h not in finished]
    broken = {os.fspath(st.task_path(h)): why for h, why in broken.items()
              if h in spec.tasks}
    counts = {"tasks": len(spec.tasks), "done": 0,
              "skipped": len(spec.tasks) - len(todo), "failed": 0}
    t0 = time.perf_counter()
    running = {}
    where = describe(executor, workers, scheduler)

    def report(last=None, start=False):
        if progress is None:
            return
        k = counts["done"] + counts["failed"]
        part = k + sum(m["fraction"] or 0.0 for m in running.values())
        elapsed = time.perf_counter() - t0
        eta = elapsed / part * (len(todo) - part) if part > 0 else None
        info = {**counts, "to_run": len(todo), "elapsed_s": elapsed, "eta_s": eta,
                "executor": where, "running": dict(running)}
        if last is not None:
            info["last"] = last
        if start:
            info["unreadable"] = broken
        progress(info)

    def on_progress(msg):
        if msg["hash"] in pending:  # not a late message of a finished task
            running[msg["hash"]] = msg
            report()

    if not todo:
        Store.create_or_open(store, spec)
        report(start=True)
        return counts
    pending = {t.hash for t in todo}
    report(start=True)  # before the executor starts: a dask cluster takes seconds
    with open_executor(executor, workers, scheduler) as pool:
        st = Store.create_or_open(store, spec)
        for task, res in results(pool, spec.command, todo,
                                 None if progress is None else on_progress):
            pending.discard(task.hash)
            running.pop(task.hash, None)
            if res["status"] == "done":
                st.write_result(res, spec.command, cls.from_dict(task.config).to_toml())
                counts["done"] += 1
            else:
                st.write_failure(res)
                counts["failed"] += 1
            report(res)
    return counts


def status(store) -> dict:
    """What a store holds.

    Returns
    -------
    dict
        ``store``, ``command``, ``sweep_hash``, ``points`` (grid points), ``tasks``
        (distinct), ``done``, ``failed``, ``unreadable`` (task files that cannot be read:
        not done, a rerun runs them again), ``pending``, ``dims`` ({name: size}) and
        ``errors`` ({hash: one-line error} of the failed tasks) and
        ``unreadable_files`` ({path: why}).
    """
    st = Store.open(store)
    meta = st.meta()
    hashes = set(meta["point_hash"])
    done, broken = st.scan()
    done &= hashes
    broken = {h: why for h, why in broken.items() if h in hashes}
    failed = {h: r.get("error") for h, r in st.failed().items()
              if h in hashes and h not in done and h not in broken}
    return {"store": str(st.path), "command": meta["command"], "sweep_hash": meta["hash"],
            "points": len(meta["point_hash"]), "tasks": len(hashes), "done": len(done),
            "failed": len(failed), "unreadable": len(broken),
            "pending": len(hashes) - len(done) - len(failed) - len(broken),
            "dims": {d["name"]: len(next(iter(d["coords"].values()))) for d in meta["dims"]},
            "errors": failed,
            "unreadable_files": {os.fspath(st.task_path(h)): why for h, why in broken.items()}}
