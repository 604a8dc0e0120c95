"""A/B timing of two versions of the engine, interleaved run by run.

The machine is shared: a single run moves by 10-25 % with what others do, so two versions
are only comparable when their runs alternate (A, B, A, B, ...) and the comparison is made
pair by pair.  Each version is a git revision (checked out into a temporary worktree) or
the working tree (``.``); each run is a fresh ``bench_edmd.py`` process of that version.
With ``--concurrent`` the two runs of a pair execute at the same time, one per core, so
both see the same load from elsewhere (identical code then gives ratios within +-3 %
on the 2-core machine, against +-10 % for alternating runs).

Usage::

    python benchmarks/ab_edmd.py HEAD~1 . wet --phi 0.25 --pairs 6
    python benchmarks/ab_edmd.py 40f775f . dry --phi 0.05 --collisions 1000000

Prints one JSON line per run and a summary: the median collisions/s of each version, the
median and range of the pair-by-pair ratio B/A, and how many pairs favour B.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from contextlib import ExitStack
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _tree(rev: str, stack: ExitStack) -> Path:
    """Source root of a revision: the working tree for '.', else a temporary worktree."""
    if rev == ".":
        return ROOT
    tmp = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="wetgas-ab-")))
    path = tmp / "tree"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-f", str(path),
                    rev], check=True, capture_output=True)
    stack.callback(subprocess.run, ["git", "-C", str(ROOT), "worktree", "remove", "--force",
                                    str(path)], capture_output=True)
    return path


def _start(tree: Path, kind: str, args: list[str]) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(tree / "src"), NUMBA_NUM_THREADS="1")
    return subprocess.Popen([sys.executable, str(tree / "benchmarks" / "bench_edmd.py"),
                             kind, *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _result(proc: subprocess.Popen) -> dict:
    out, err = proc.communicate()
    if proc.returncode != 0:
        raise RuntimeError(f"benchmark run failed ({proc.returncode}):\n{err}")
    return json.loads(out.strip().splitlines()[-1])


def _run(tree: Path, kind: str, args: list[str]) -> dict:
    return _result(_start(tree, kind, args))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", help="base revision (git rev, or . for the working tree)")
    ap.add_argument("b", help="new revision (git rev, or . for the working tree)")
    ap.add_argument("kind", choices=("dry", "wet"))
    ap.add_argument("--phi", type=float, default=0.25)
    ap.add_argument("--n", type=int, default=32000)
    ap.add_argument("--collisions", type=int, default=1_000_000)
    ap.add_argument("--pairs", type=int, default=4)
    ap.add_argument("--concurrent", action="store_true",
                    help="run the two versions of a pair at the same time (one per core)")
    a = ap.parse_args(argv)
    if a.pairs < 1:
        ap.error(f"--pairs must be >= 1, got {a.pairs}")
    args = ["--n", str(a.n), "--phi", str(a.phi), "--collisions", str(a.collisions)]
    rates = {"a": [], "b": []}
    with ExitStack() as stack:
        trees = {"a": _tree(a.a, stack), "b": _tree(a.b, stack)}
        for k in ("a", "b"):  # compile (and cache) each version once, untimed
            _run(trees[k], a.kind, ["--n", "2000", "--collisions", "1000", "--warmup", "0"])
        for p in range(a.pairs):
            if a.concurrent:
                procs = {k: _start(trees[k], a.kind, args) for k in ("a", "b")}
                res = {k: _result(procs[k]) for k in ("a", "b")}
            else:
                res = {k: _run(trees[k], a.kind, args) for k in ("a", "b")}
            for k in ("a", "b"):
                rates[k].append(res[k]["collisions_per_s"])
                print(json.dumps({"pair": p, "version": getattr(a, k), "kind": a.kind,
                                  "phi": a.phi, "collisions_per_s": res[k]["collisions_per_s"],
                                  "load": res[k]["load_before"]}), flush=True)
    ratio = [b / x for x, b in zip(rates["a"], rates["b"], strict=True)]
    print(json.dumps({"summary": True, "a": a.a, "b": a.b, "kind": a.kind, "phi": a.phi,
                      "concurrent": a.concurrent,
                      "median_a": statistics.median(rates["a"]),
                      "median_b": statistics.median(rates["b"]),
                      "ratio_b_over_a_median": statistics.median(ratio),
                      "ratio_min": min(ratio), "ratio_max": max(ratio),
                      "pairs_b_faster": sum(r > 1 for r in ratio), "pairs": len(ratio)}))


if __name__ == "__main__":
    main()
