"""A real dask.distributed LocalCluster on 127.0.0.1 with 2 worker processes (and a
process pool): results bitwise equal per task to the serial executor; a worker killed with
SIGKILL mid-sweep, and the sweep still completes with every task exactly once; a second
run of a complete sweep runs nothing."""

import gc
import os
import signal

import numpy as np
import pytest

from wetgas.sweep import parse_sweep, run_sweep
from wetgas.sweep.executors import open_executor
from wetgas.sweep.store import Store

TEXT = """
command = "simulate"
[base]
dim = 2
n = 30
density = 0.05
model = "minimal"
rcrit = 1.1
temperature = 1.0
thermostat = true
collisions = 30000
[sweep]
grid = { eloss_over_t = [0.05, 0.2] }
seeds = 3
"""

#: distributed, starting a cluster on the loaded 2-core machine, now and then drops a
#: socket of a connection attempt it retried without closing it; the garbage collector
#: reports it as an unraisable ResourceWarning (collected below, within this module)
pytestmark = pytest.mark.filterwarnings(
    "ignore:Exception ignored in. <socket.socket:pytest.PytestUnraisableExceptionWarning")

#: summary entries that are wall-clock measurements, not results
TIMING = {"wall_s", "collisions_per_s", "events_per_s"}


@pytest.fixture(scope="module")
def client():
    with open_executor("dask", workers=2) as c:
        gc.collect()
        yield c
    gc.collect()


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    store = tmp_path_factory.mktemp("serial") / "store"
    assert run_sweep(parse_sweep(TEXT), store)["done"] == 6
    return Store(store)


def assert_same_results(a: Store, b: Store):
    assert a.done() == b.done() and len(a.done()) == 6
    for h in a.done():
        x, y = a.read_result(h), b.read_result(h)
        assert x.attrs["config_toml"] == y.attrs["config_toml"]
        assert set(x.data_vars) == set(y.data_vars)
        for k in set(x.data_vars) - TIMING:
            nan = x[k].dtype.kind == "f"
            assert x[k].dtype == y[k].dtype, k
            assert np.array_equal(x[k].values, y[k].values, equal_nan=nan), k


def test_workers_are_single_threaded_processes_on_loopback(client):
    env = client.run(lambda: os.environ.get("NUMBA_NUM_THREADS"))
    assert list(env.values()) == ["1", "1"]
    assert all(addr.startswith("tcp://127.0.0.1:") for addr in env)
    assert len(set(client.run(os.getpid).values()) | {os.getpid()}) == 3


def test_dask_and_process_pool_results_are_bitwise_the_serial_ones(client, serial, tmp_path):
    spec = parse_sweep(TEXT)
    assert run_sweep(spec, tmp_path / "dask", executor=client)["done"] == 6
    assert_same_results(serial, Store(tmp_path / "dask"))
    assert run_sweep(spec, tmp_path / "pool", executor="processes", workers=2)["done"] == 6
    assert_same_results(serial, Store(tmp_path / "pool"))
    # a second run of a complete sweep submits nothing
    assert run_sweep(spec, tmp_path / "dask", executor=client) == \
        {"tasks": 6, "done": 0, "skipped": 6, "failed": 0}


def test_a_worker_killed_mid_sweep_loses_nothing_and_duplicates_nothing(client, serial,
                                                                        tmp_path):
    killed = []

    def kill_a_busy_worker(info):
        if info.get("last") is None or killed:
            return
        processing = client.processing()  # one snapshot: after the kill the scheduler
        busy = [w for w, keys in processing.items() if keys]  # forgets the dead worker
        if not busy:  # between two tasks: try at the next result
            return
        pids = client.run(os.getpid, workers=busy[:1])
        ((addr, pid),) = pids.items()
        os.kill(pid, signal.SIGKILL)
        killed.append((addr, processing[addr]))

    store = tmp_path / "killed"
    counts = run_sweep(parse_sweep(TEXT), store, executor=client, progress=kill_a_busy_worker)
    assert killed and killed[0][1]  # the worker was running a task when it died
    assert counts == {"tasks": 6, "done": 6, "skipped": 0, "failed": 0}
    names = sorted(p.name for p in (store / "tasks").iterdir())
    assert names == sorted(f"{h}.nc" for h in serial.done())  # each task exactly once
    assert not list((store / "failed").iterdir())
    assert_same_results(serial, Store(store))
    # the nanny restarts it; a fresh worker imports numpy, numba and wetgas, which on the
    # loaded 2-core machine can take well over 30 s (a suspected cause of a rare failure)
    client.wait_for_workers(2, timeout=180)


def test_running_tasks_report_through_dask_s_event_channel(client):
    """A task's progress messages (Worker.log_event) reach this process, in its thread,
    each with the task's own counts; a process pool carries none."""
    from wetgas.sweep.executors import results

    spec = parse_sweep(TEXT)
    tasks = list(spec.tasks.values())[:2]
    seen = []
    got = list(results(client, spec.command, tasks, on_progress=seen.append,
                       report_every=0.0))  # a message at every engine boundary
    assert {t.hash for t, _ in got} == {t.hash for t in tasks}
    assert all(r["status"] == "done" for _, r in got)
    # the newest message of each task at every look: at least the last, fraction 1
    assert {m["hash"] for m in seen} == {t.hash for t in tasks}
    assert {m["total"] for m in seen} == {30000} and max(m["fraction"] for m in seen) == 1.0
    with open_executor("processes", workers=1) as pool:
        seen.clear()
        assert len(list(results(pool, spec.command, tasks[:1], on_progress=seen.append,
                                report_every=0.0))) == 1
    assert seen == []
