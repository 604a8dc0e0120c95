"""What a worker runs: one task of a sweep, from its configuration dict to a result dict.

:func:`run_task` is the only function executors call.  It is importable without numba or
the engine (they are imported when a task runs), takes and returns plain picklable
values, never raises for a failing run (the error comes back as a result, so that one bad
task cannot take a worker down or stop the others), and stamps every result with its
provenance: wetgas version, git commit (when the package runs from a git checkout),
numba and numpy versions, host, process id, start time and wall time.
"""

from __future__ import annotations

import functools
import os
import platform
import subprocess
import time
import traceback
from datetime import UTC, datetime
from pathlib import Path

__all__ = ["run_task", "provenance", "WORKER_ENV", "PROGRESS_EVERY_S", "PROGRESS_TOPIC",
           "dask_report"]

#: Environment of worker processes: one thread per worker (the workers are the
#: parallelism), for numba and the BLAS behind numpy's QR.
WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "OPENBLAS_NUM_THREADS": "1"}


#: Wall seconds between two progress messages of a running task.
PROGRESS_EVERY_S = 2.0
#: The dask event topic of those messages (``Worker.log_event``/``Client.subscribe_topic``).
PROGRESS_TOPIC = "wetgas-task-progress"


def dask_report(msg: dict) -> None:
    """Send a running task's progress message to the dask clients that subscribed to
    :data:`PROGRESS_TOPIC` (dask's own event channel; call it in a dask worker)."""
    from distributed import get_worker

    get_worker().log_event(PROGRESS_TOPIC, msg)


def _throttled(report, expect_hash: str, every: float):
    """The run's progress callback: a message ``{hash, phase, done, total, fraction}``
    (the counts of the run's own progress line) to ``report`` at most every ``every``
    seconds; it never stops the run."""
    last = [time.monotonic()]

    def progress(info):
        now = time.monotonic()
        if now - last[0] >= every:
            last[0] = now
            done = info.get("done", info.get("collisions"))
            total = info.get("total", info.get("target_collisions"))
            f = info.get("fraction")
            report({"hash": expect_hash, "phase": str(info["phase"]),  # msgpack-able
                    "done": None if done is None else int(done),
                    "total": None if total is None else int(total),
                    "fraction": None if f is None else float(f)})
        return False

    return progress


@functools.cache
def _git() -> dict:
    src = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "-C", str(src), "rev-parse", "HEAD"],
                                capture_output=True, text=True, timeout=10)
        if commit.returncode != 0:
            return {}
        dirty = subprocess.run(["git", "-C", str(src), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10)
    except (OSError, subprocess.SubprocessError):
        return {}
    return {"git_commit": commit.stdout.strip(),
            "git_dirty": bool(dirty.stdout.strip()) if dirty.returncode == 0 else None}


@functools.cache
def _static() -> dict:
    import numba
    import numpy

    import wetgas

    return {"wetgas_version": wetgas.__version__, **_git(), "numba_version": numba.__version__,
            "numpy_version": numpy.__version__, "python_version": platform.python_version(),
            "host": platform.node()}


def provenance() -> dict:
    """Where and with what a task runs (the static part; :func:`run_task` adds times)."""
    return {**_static(), "pid": os.getpid()}


def _run(command: str, config: dict, expect_hash: str, report, every) -> dict:
    from wetgas.sweep.spec import config_class

    cls = config_class(command)
    cfg = cls.from_dict(config)
    if cfg.config_hash() != expect_hash:
        raise RuntimeError(f"the worker's wetgas reads this configuration with hash "
                           f"{cfg.config_hash()}, the sweep's with {expect_hash}: driver "
                           "and workers run different wetgas versions")
    every = PROGRESS_EVERY_S if every is None else every
    progress = None if report is None else _throttled(report, expect_hash, every)
    if command == "simulate":
        from wetgas.runs.simulate import run_config

        return run_config(cfg, catch_sigint=False, progress=progress)
    from wetgas.runs.lyapunov import run_lyapunov

    return run_lyapunov(cfg, catch_sigint=False, progress=progress)


def run_task(command: str, config: dict, expect_hash: str, report=None,
             report_every: float | None = None) -> dict:
    """Run one task; never raises for a failing run.

    Parameters
    ----------
    command : {'simulate', 'lyapunov'}
        The sweep's command.
    config : dict
        The task's normalised configuration (:attr:`Task.config <wetgas.sweep.spec.Task>`).
    expect_hash : str
        Its configuration hash, checked in the worker (a worker running another wetgas
        version would otherwise store a different run under this name).
    report : callable, optional
        ``report(msg)`` while the task runs, at most every ``report_every`` seconds
        (default :data:`PROGRESS_EVERY_S`): ``msg`` has ``hash``, ``phase``, ``done``,
        ``total`` (the run's own counts: collisions of the phase, or so far with
        ``total`` the target) and ``fraction`` (of the task).  :func:`dask_report` in a
        dask worker.

    Returns
    -------
    dict
        ``status`` ('done' or 'failed'), ``hash``, ``provenance`` (dict: versions, host,
        ``pid``, ``started`` (UTC, ISO 8601), ``task_wall_s``), and ``summary`` (the
        command's JSON summary dict) when done, ``error`` (one line) and ``traceback``
        when failed.
    """
    started = datetime.now(UTC).isoformat(timespec="seconds")
    t0 = time.perf_counter()
    try:
        summary = _run(command, config, expect_hash, report, report_every)
        out = {"status": "done", "summary": summary}
    except Exception as exc:  # a failing task is a result: recorded, the others go on
        out = {"status": "failed", "error": f"{type(exc).__name__}: {exc}",
               "traceback": traceback.format_exc()}
    prov = provenance()
    prov.update(started=started, task_wall_s=time.perf_counter() - t0)
    out.update(hash=expect_hash, provenance=prov)
    return out
