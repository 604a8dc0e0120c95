"""Where the tasks of a sweep run: in this process, a process pool, or dask.distributed.

No scheduler of our own: :func:`results` hands the tasks to the executor and yields each
result as it completes (``concurrent.futures.as_completed`` or
``distributed.as_completed``).  Running tasks report their progress where the executor
carries it: in this process directly, from dask workers through dask's own event channel
(``Worker.log_event`` to ``Client.subscribe_topic``); a process pool has none, its tasks
report when they finish.  Executors by name:

``serial``
    in this process, one task after the other;
``processes``
    :class:`concurrent.futures.ProcessPoolExecutor` with W spawned workers;
``dask``
    a :class:`distributed.LocalCluster` of W single-threaded worker processes
    on the loopback interface, or, with ``scheduler``, the running dask
    cluster at that address (any cluster: dask-jobqueue, dask-ssh, ...).

The Python API also takes a ready :class:`concurrent.futures.Executor` or
:class:`distributed.Client`, which it uses and leaves running.  Workers the sweep starts
run with :data:`~wetgas.sweep.tasks.WORKER_ENV` (one numba and one BLAS thread each).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import os
import threading
import time

from wetgas.sweep.spec import SweepError
from wetgas.sweep.tasks import PROGRESS_TOPIC, WORKER_ENV, dask_report, run_task

__all__ = ["EXECUTORS", "CONNECT_TIMEOUT_S", "check_executor", "open_executor", "results",
           "describe"]

EXECUTORS = ("serial", "processes", "dask")
#: Seconds to wait for a dask scheduler given by address.
CONNECT_TIMEOUT_S = 5
#: Seconds between two looks for finished dask tasks and progress messages.
POLL_S = 0.1


def describe(executor, workers, scheduler) -> str:
    """What :func:`open_executor` will start or use, in words (said before it starts:
    a dask cluster takes seconds)."""
    if not isinstance(executor, str):
        return f"the given {type(executor).__name__}"
    w = workers or os.cpu_count() or 1
    if executor == "serial":
        return "in this process"
    if executor == "processes":
        return f"a pool of {w} processes"
    if scheduler is not None:
        return f"the dask scheduler at {scheduler}"
    return f"a dask LocalCluster of {w} workers (starting it takes seconds)"


def _is_client(obj) -> bool:
    from distributed import Client

    return isinstance(obj, Client)


def check_executor(executor, workers, scheduler) -> None:
    """Validate the executor arguments before anything starts or is written.

    Raises
    ------
    SweepError
        Naming ``executor``, ``workers`` or ``scheduler``.
    """
    if isinstance(executor, cf.Executor) or _is_client(executor):
        if workers is not None or scheduler is not None:
            raise SweepError("workers/scheduler", (workers, scheduler),
                             "left out when a ready executor or Client is given")
        return
    if executor not in EXECUTORS:
        raise SweepError("executor", executor, f"one of {', '.join(EXECUTORS)}, a "
                         "concurrent.futures.Executor or a distributed.Client")
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, int) or not \
                1 <= workers <= 4096:
            raise SweepError("workers", workers, "an integer in [1, 4096]")
        if executor == "serial" and workers != 1:
            raise SweepError("workers", workers, "1 (or left out) with executor serial")
        if scheduler is not None:
            raise SweepError("workers", workers, "left out with --scheduler (the running "
                             "cluster has its workers)")
    if scheduler is not None:
        if executor != "dask":
            raise SweepError("scheduler", scheduler, "used with executor dask only")
        if not isinstance(scheduler, str) or "://" not in scheduler or \
                not scheduler.split("://", 1)[1]:
            raise SweepError("scheduler", scheduler, "a dask scheduler address "
                             "PROTOCOL://HOST:PORT, e.g. tcp://10.0.0.1:8786")


@contextlib.contextmanager
def _worker_env():
    """WORKER_ENV in os.environ while workers are spawned (they inherit it)."""
    old = {k: os.environ.get(k) for k in WORKER_ENV}
    os.environ.update(WORKER_ENV)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@contextlib.contextmanager
def open_executor(executor="serial", workers: int | None = None,
                  scheduler: str | None = None):
    """The executor to run a sweep on, shut down afterwards if this function started it.

    Parameters
    ----------
    executor : {'serial', 'processes', 'dask'} or Executor or distributed.Client
    workers : int, optional
        Worker processes to start (default: the CPU count).
    scheduler : str, optional
        Address of a running dask scheduler (``executor='dask'``).

    Yields
    ------
    None, concurrent.futures.Executor or distributed.Client
        ``None`` for ``serial``.

    Raises
    ------
    SweepError
        ``scheduler``: no answer within :data:`CONNECT_TIMEOUT_S` seconds.
    """
    check_executor(executor, workers, scheduler)
    if not isinstance(executor, str):
        yield executor
        return
    if executor == "serial":
        yield None
        return
    w = workers or os.cpu_count() or 1
    if executor == "processes":
        import multiprocessing

        with _worker_env(), cf.ProcessPoolExecutor(
                max_workers=w, mp_context=multiprocessing.get_context("spawn")) as pool:
            try:
                yield pool
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                raise
        return
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            raise SweepError("scheduler", scheduler, f"the address of a running dask "
                             f"scheduler (no answer within {CONNECT_TIMEOUT_S} s: "
                             f"{exc})") from None
        except ValueError as exc:
            raise SweepError("scheduler", scheduler, f"a dask scheduler address ({exc})") \
                from None
        with client:
            yield client
        return
    with LocalCluster(n_workers=w, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, env=dict(WORKER_ENV),
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client


def _failed(task, exc: BaseException) -> dict:
    return {"status": "failed", "hash": task.hash, "provenance": {},
            "error": f"{type(exc).__name__}: {exc} (the worker running it was lost or the "
                     "executor failed)", "traceback": ""}


def _dask_completed(client, futures, on_progress):
    """``distributed.as_completed`` over ``futures``; between results, in this thread,
    ``on_progress(msg)`` with the newest progress message of every running task (dask
    delivers them to a handler on its event-loop thread, which only keeps them)."""
    from distributed import as_completed

    ac = as_completed(list(futures))
    if on_progress is None:
        yield from ac
        return
    newest, lock = {}, threading.Lock()

    def keep(event):
        _, msg = event
        with lock:
            newest[msg["hash"]] = msg

    def hand_on():
        with lock:
            msgs = list(newest.values())
            newest.clear()
        for msg in msgs:
            on_progress(msg)

    client.subscribe_topic(PROGRESS_TOPIC, keep)
    try:
        while not ac.is_empty():
            while ac.has_ready():
                yield next(ac)
            hand_on()
            if not ac.has_ready():
                time.sleep(POLL_S)
        hand_on()  # a worker sends a task's messages before its result: none is lost
    finally:
        client.unsubscribe_topic(PROGRESS_TOPIC)


def results(pool, command: str, tasks, on_progress=None, report_every: float | None = None):
    """Run ``tasks`` on ``pool`` and yield ``(task, result)`` as each completes.

    Parameters
    ----------
    pool : None, concurrent.futures.Executor or distributed.Client
        From :func:`open_executor`.
    command : str
    tasks : list of Task
    on_progress : callable, optional
        ``on_progress(msg)`` in this thread while tasks run (the messages of
        :func:`~wetgas.sweep.tasks.run_task`'s ``report``: serial and dask; a process
        pool's tasks send none).
    report_every : float, optional
        Seconds between two messages of a running task (default
        :data:`~wetgas.sweep.tasks.PROGRESS_EVERY_S`).

    Yields
    ------
    (Task, dict)
        The result dict of :func:`~wetgas.sweep.tasks.run_task`; an executor-level failure
        (a worker lost for good, a broken pool) comes as a 'failed' result.
    """
    if pool is None:
        for t in tasks:
            yield t, run_task(command, t.config, t.hash, on_progress, report_every)
        return
    if isinstance(pool, cf.Executor):
        futures = {pool.submit(run_task, command, t.config, t.hash): t for t in tasks}
        done = cf.as_completed(futures)
    else:
        report = None if on_progress is None else dask_report
        futures = {pool.submit(run_task, command, t.config, t.hash, report, report_every,
                               key=f"wetgas-{t.hash}"): t for t in tasks}
        done = _dask_completed(pool, futures, on_progress)
    try:
        for f in done:
            task = futures[f]
            try:
                yield task, f.result()
            except Exception as exc:  # lost worker, broken pool: the task failed here
                yield task, _failed(task, exc)
    finally:
        for f in futures:
            f.cancel()
