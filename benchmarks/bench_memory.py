"""Memory a simulation needs per particle: the number behind runs.simulate.check_memory.

One JSON record per (D, N, model): the traced peak of numpy allocations during a run of N
collisions (tracemalloc sees numpy's buffers, not the interpreter's), per particle, and
the process's peak RSS.  Run each case in its own process so that the peaks do not mix:

    python benchmarks/bench_memory.py 3 100000 minimal
"""

from __future__ import annotations

import json
import resource
import sys
import tracemalloc

from wetgas.runs.config import RunConfig
from wetgas.runs.simulate import BYTES_PER_PARTICLE, run_config


def main(dim: int, n: int, model: str) -> dict:
    wet = model != "dry"
    cfg = RunConfig.from_dict({"dim": dim, "n": n, "phi": 0.05, "model": model,
                               "eloss": 0.1 if wet else None, "rcrit": 1.1 if wet else None,
                               "temperature": 1.0, "collisions": n, "seed": 1})
    tracemalloc.start()
    run_config(cfg)
    _, peak = tracemalloc.get_traced_memory()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # kB on Linux
    return {"dim": dim, "n": n, "model": model, "traced_peak_bytes_per_particle": peak / n,
            "max_rss_bytes": rss, "assumed_bytes_per_particle": BYTES_PER_PARTICLE}


if __name__ == "__main__":
    print(json.dumps(main(int(sys.argv[1]), int(sys.argv[2]), sys.argv[3])))
