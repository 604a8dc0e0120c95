"""The event-log classifier behind ``bench_edmd.py fresh`` (numbers in docs/performance.md)."""

import importlib.util
from pathlib import Path

import numpy as np


def _bench():
    path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_edmd.py"
    spec = importlib.util.spec_from_file_location("bench_edmd", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _log(events):
    kind, i, j = zip(*events, strict=True)
    return {"kind": np.array(kind, dtype=object), "i": np.array(i), "j": np.array(j)}


def test_first_arrival_interruptions_classifies_each_new_bridge():
    f = _bench().first_arrival_interruptions
    log = _log([
        ("capture", 0, 1),     # bridge A: reaches r_crit undisturbed
        ("capture", 2, 3),     # bridge B: disturbed by 3's collision with 4
        ("core", 4, 3),
        ("rupture", 1, 0),     # A's first arrival (either order of the pair)
        ("capture", 5, 6),     # bridge C: its partner 6 forms a second bridge first
        ("capture", 6, 7),     # bridge D: undisturbed, ends by a reflection
        ("reflection", 7, 6),
        ("rupture", 3, 2),     # B's arrival: no longer counted
    ])
    assert f(log) == (2, 2)
