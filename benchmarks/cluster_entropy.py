"""KS entropy per core collision of isolated bound square-well clusters (issue 16).

One JSON line per (D, s, r_crit): g_s = h_KS t / C with its seed error, lambda_max per
collision, and the per-seed values (cluster shape and angular momentum vary by seed).

    python benchmarks/cluster_entropy.py --dims 2 3 --sizes 2 3 4 5 --rcrit 1.05 1.1 1.2 \
        --seeds 6 --collisions 20000 > clusters.jsonl
    python benchmarks/cluster_entropy.py --table clusters.jsonl
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

from wetgas.analysis.clusters import cluster_entropy


def table(path: str) -> str:
    rows = [json.loads(line) for line in open(path)]
    out = ["| D | s | r_crit | rotation | g_s (nats per core collision) | lambda_max per collision"
           " | seeds (failed) | collisions |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['dim']} | {r['size']} | {r['rcrit']} | {r['rotation']} | "
                   f"{r['g']:.3f} ± {r['g_error']:.3f} | {r['lam']:.3f} ± {r['lam_error']:.3f} | "
                   f"{len(r['seeds'])} ({len(r['failed_seeds'])}) | {r['collisions']} |")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dims", type=int, nargs="+", default=[2, 3])
    ap.add_argument("--sizes", type=int, nargs="+", default=[2, 3, 4, 5])
    ap.add_argument("--rcrit", type=float, nargs="+", default=[1.05, 1.1, 1.2])
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--collisions", type=int, default=20000)
    ap.add_argument("--rotation", default="thermal", choices=["thermal", "zero"])
    ap.add_argument("--table", help="print the Markdown table of a JSON-lines file")
    a = ap.parse_args()
    if a.table:
        print(table(a.table))
        return
    for dim in a.dims:
        for size in a.sizes:
            for rc in a.rcrit:
                t0 = time.perf_counter()
                r = cluster_entropy(dim, size, rc, seeds=range(1, a.seeds + 1),
                                    collisions=a.collisions, rotation=a.rotation)
                rec = dataclasses.asdict(r) | {"wall_s": time.perf_counter() - t0}
                print(json.dumps(rec), flush=True)


if __name__ == "__main__":
    main()
