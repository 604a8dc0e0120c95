"""wetgas's engine against Smallenburg's SingleEvent C code (issue 18, goal 1).

The reference is the ``Single`` variant of the public repository FSmallenburg/EDMD
(one event scheduled per particle, neighbour lists, 3-D monodisperse hard spheres).
Nothing of it lives in this repository: ``build`` takes the path of *your* checkout,
copies ``Single/`` into a work directory, makes four textual changes to the copy and
compiles it with the flags of its Makefile (``gcc -Wall -Ofast -funroll-loops
-march=native -lm``):

* ``initialconfig = 1``: start from the code's own FCC lattice (N = 4 k^3; 32 000 = 4 x 20^3);
* ``usethermostat = 0``: microcanonical, as the paper's benchmarks and wetgas's dry gas
  (the shipped value 1 kicks N/100 particles every 0.01 time units: at phi = 0.05 that is
  more kicks than collisions, though they cost it only 5-9 %: docs/performance.md);
* ``main`` reads N, phi, the melting collisions and the timed collisions from its
  arguments, runs until the collision counter has passed the melt, then times (CPU time of
  the process, ``clock()``) the next collisions and prints one ``BENCH`` line;
* no final snapshot file.

``run`` then times the two codes alternately (C, wetgas, C, wetgas, ... in one process
tree, each run a fresh process), both melted by the same number of collisions (wetgas from
its random initial state, C from its lattice) and timed over the same number of collisions
on one core, and prints one JSON line per run and per round: collisions per CPU-second of
each, the ratio wetgas / C, and the load average.

Usage::

    python benchmarks/bench_vs_c.py build /path/to/EDMD /tmp/edmd_bench
    python benchmarks/bench_vs_c.py run --c-binary /tmp/edmd_bench/md_bench --phi 0.05 \\
        --collisions 500000 --rounds 3
    python benchmarks/bench_vs_c.py run --c-binary /tmp/edmd_bench/md_bench --phi 0.05 \\
        --collisions 500000 --rounds 3 --base /path/to/a/worktree/of/main   # before/after
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CFLAGS = ["-Wall", "-Ofast", "-funroll-loops", "-march=native"]

_MAIN = r"""int main(int argc, char** argv)
{
    if (argc != 5) { printf("usage: md_bench N phi melt_collisions timed_collisions\n"); return 2; }
    N = atoi(argv[1]);
    packfrac = atof(argv[2]);
    unsigned int melt = (unsigned int)atol(argv[3]);
    unsigned int count = (unsigned int)atol(argv[4]);
    maxtime = 1e300;
    init();
    while (colcounter < melt) step();
    unsigned int c0 = colcounter;
    clock_t t0 = clock();
    while (colcounter - c0 < count) step();
    double cpu = (double)(clock() - t0) / CLOCKS_PER_SEC;
    printf("BENCH collisions=%u cpu_s=%.6f simtime=%.6f\n", colcounter - c0, cpu, simtime);
    printstuff();
    free(celllist);
    free(particles);
    free(eventlists);
    return 0;
}
"""


def _sub(text: str, pattern: str, repl: str) -> str:
    new, k = re.subn(pattern, lambda _m: repl, text, count=1, flags=re.S)
    if k != 1:
        raise SystemExit(f"build: pattern {pattern!r} not found in mdSingle.c "
                         "(a different version of the C code?)")
    return new


def build(edmd: Path, work: Path) -> Path:
    """Patched copy of EDMD/Single in ``work`` and its binary ``work/md_bench``."""
    src = edmd / "Single"
    work.mkdir(parents=True, exist_ok=True)
    for name in ("mdSingle.h", "mt19937ar.c"):
        shutil.copy(src / name, work / name)
    text = (src / "mdSingle.c").read_text()
    text = _sub(text, r"int initialconfig = 0;", "int initialconfig = 1;")
    text = _sub(text, r"const int usethermostat = 1;", "const int usethermostat = 0;")
    text = _sub(text, r"int main\(\)\s*\{.*?\n\}\n", _MAIN)
    text = "#include <time.h>\n" + text
    (work / "mdSingle_bench.c").write_text(text)
    binary = work / "md_bench"
    subprocess.run(["gcc", *CFLAGS, "mdSingle_bench.c", "-o", binary.name, "-lm"],
                   cwd=work, check=True)
    return binary


def _load():
    return os.getloadavg()


def run_c(binary: Path, n: int, phi: float, melt: int, count: int) -> dict:
    out = subprocess.run([str(binary.resolve()), str(n), str(phi), str(melt), str(count)],
                         cwd=binary.parent, check=True, capture_output=True, text=True).stdout
    m = re.search(r"BENCH collisions=(\d+) cpu_s=([\d.]+) simtime=([\d.]+)", out)
    pf = re.search(r"Packing fraction\s*:\s*([\d.]+)", out)
    if m is None or pf is None:
        raise RuntimeError(f"C run printed no BENCH line:\n{out}")
    coll, cpu = int(m.group(1)), float(m.group(2))
    return {"code": "C", "collisions": coll, "cpu_s": cpu, "collisions_per_s": coll / cpu,
            "phi_check": float(pf.group(1))}


def run_wetgas(n: int, phi: float, melt: int, count: int, root: Path = ROOT) -> dict:
    """One ``bench_edmd.py dry`` run of the source tree ``root`` (this one by default)."""
    env = dict(os.environ, PYTHONPATH=str(root / "src"), NUMBA_NUM_THREADS="1")
    out = subprocess.run([sys.executable, str(root / "benchmarks" / "bench_edmd.py"), "dry",
                          "--n", str(n), "--phi", str(phi), "--warmup", str(melt),
                          "--collisions", str(count)],
                         env=env, check=True, capture_output=True, text=True).stdout
    rec = json.loads(out.strip().splitlines()[-1])
    return {"code": "wetgas", "collisions": rec["collisions"], "cpu_s": rec["cpu_s"],
            "collisions_per_s": rec["collisions_per_cpu_s"],
            "wall_collisions_per_s": rec["collisions_per_s"]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    b = sub.add_parser("build", help="patch and compile a copy of EDMD/Single")
    b.add_argument("edmd", type=Path, help="checkout of FSmallenburg/EDMD")
    b.add_argument("work", type=Path, help="directory for the patched copy and binary")
    r = sub.add_parser("run", help="time the two codes alternately")
    r.add_argument("--c-binary", type=Path, required=True)
    r.add_argument("--n", type=int, default=32000)
    r.add_argument("--phi", type=float, default=0.25)
    r.add_argument("--melt", type=int, default=None,
                   help="melting collisions before the timing (default 5 N)")
    r.add_argument("--collisions", type=int, default=1_000_000)
    r.add_argument("--rounds", type=int, default=3)
    r.add_argument("--base", type=Path, default=None,
                   help="a second wetgas source tree (e.g. a worktree of main), timed in "
                        "every round as well: before and after against the same C runs")
    a = ap.parse_args(argv)
    if a.what == "build":
        print(build(a.edmd, a.work))
        return
    if a.rounds < 1 or a.collisions < 1:
        ap.error("--rounds and --collisions must be >= 1")
    melt = 5 * a.n if a.melt is None else a.melt
    codes = ("C", "wetgas") + (("base",) if a.base is not None else ())
    ratios, base_ratios = [], []
    for k in range(a.rounds):
        recs = {}
        # rotate which code goes first so that a drift of the load favours none
        order = codes[k % len(codes):] + codes[:k % len(codes)]
        for code in order:
            load0 = _load()
            if code == "C":
                rec = run_c(a.c_binary, a.n, a.phi, melt, a.collisions)
            else:
                rec = run_wetgas(a.n, a.phi, melt, a.collisions,
                                 ROOT if code == "wetgas" else a.base)
                rec["code"] = code
            rec.update(round=k + 1, n=a.n, phi=a.phi, melt=melt, load_before=load0,
                       load_after=_load())
            print(json.dumps(rec), flush=True)
            recs[code] = rec
        c = recs["C"]["collisions_per_s"]
        ratio = recs["wetgas"]["collisions_per_s"] / c
        ratios.append(ratio)
        out = {"round": k + 1, "phi": a.phi, "n": a.n,
               "wetgas_per_s": recs["wetgas"]["collisions_per_s"], "c_per_s": c,
               "ratio_wetgas_over_c": ratio, "load": _load()}
        if "base" in recs:
            base_ratios.append(recs["base"]["collisions_per_s"] / c)
            out.update(base_per_s=recs["base"]["collisions_per_s"],
                       ratio_base_over_c=base_ratios[-1],
                       ratio_wetgas_over_base=ratio / base_ratios[-1])
        print(json.dumps(out), flush=True)
    summary = {"summary": True, "phi": a.phi, "n": a.n, "collisions": a.collisions,
               "ratios": ratios, "min": min(ratios), "max": max(ratios),
               "median": statistics.median(ratios)}
    if base_ratios:
        summary.update(base_ratios=base_ratios, base_median=statistics.median(base_ratios))
    print(json.dumps(summary), flush=True)


if __name__ == "__main__":
    main()
