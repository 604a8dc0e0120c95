"""The main job, ``wetgas reproduce``: every figure, the paper check and the theory tables.

``quick`` keeps everything a laptop does in about a minute; the full run uses finer
tables.  All files are written atomically into one output directory with a manifest.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

import wetgas
from wetgas.io.atomic import atomic_write
from wetgas.io.text import dumps, table


def write_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file and an atomic rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path) as fh:
        fh.write(text.encode())
    return path


def kse_table(dim: int, model: str, measure: str, eps, r_crits) -> str:
    """CSV of A_D, B_D and P_bound on an (eps, r_crit) grid."""
    from wetgas.theory.kse import kse_coefficients

    lines = ["# wetgas " + wetgas.__version__ + f": KSE coefficients, D={dim}, model={model}, "
             f"measure={measure}; h_KS/(N nu) = -A ln(n sigma^D) + B",
             "eps,r_crit,A,B,P_bound"]
    e, rc = np.meshgrid(np.asarray(eps, float), np.asarray(r_crits, float))
    res = kse_coefficients(dim, e, rc, model=model, measure=measure)
    for row in zip(e.ravel(), rc.ravel(), np.ravel(res.A), np.ravel(res.B),
                   np.ravel(res.P_bound), strict=True):
        lines.append("{:.6g},{:.6g},{:.12g},{:.10g},{:.12g}".format(*row))
    return "\n".join(lines) + "\n"


def simulation_figures(out: Path, *, quick: bool, progress=None) -> list[Path]:
    """Run the simulation experiments, store their data (JSON) and draw their figures."""
    from wetgas.figures import simulation as fsim
    from wetgas.figures.base import save
    from wetgas.runs import experiments

    if quick:
        bond = experiments.bond_numbers(progress=progress)
        cool = experiments.free_cooling(progress=progress)
        kse = experiments.kse_density(progress=progress)
    else:
        bond = experiments.bond_numbers(t_over_e=(20.0, 10.0, 5.0, 2.0), n=8000,
                                        warmup=400_000, samples=80, every=20_000,
                                        blocks=8, progress=progress)
        cool = experiments.free_cooling(n=4000, seeds=tuple(range(5, 13)), points=20,
                                        progress=progress)
        kse = experiments.kse_density(eps=(0.0, 0.05, 0.1),
                                      densities=(0.0255, 0.0403, 0.0637, 0.101, 0.127),
                                      collisions=40_000, transient=4_000, progress=progress)
    written = [write_text(out / "data" / "bond_numbers.json", dumps(bond) + "\n"),
               write_text(out / "data" / "free_cooling.json", dumps(cool) + "\n"),
               write_text(out / "data" / "kse_measured.json", dumps(kse) + "\n")]
    written += save(fsim.bond_numbers(bond), out / "figures", "fig_bond_numbers")
    written += save(fsim.free_cooling(cool), out / "figures", "fig_free_cooling")
    written += save(fsim.kse_measured(kse), out / "figures", "fig_kse_measured")
    return written


def reproduce(out, *, quick: bool = True, progress=None) -> list[Path]:
    """Run the main job into ``out``; return the files written."""
    from wetgas.figures import render
    from wetgas.theory.paper_check import paper_check

    say = progress or (lambda msg: None)
    out = Path(out)
    t0 = time.perf_counter()
    written = render(out / "figures", progress=say)

    say("paper check")
    rows = paper_check()
    written.append(write_text(out / "paper_check.json", dumps(rows) + "\n"))
    written.append(write_text(out / "paper_check.txt",
                              table(rows, ["quantity", "paper", "computed", "agrees", "note"])
                              + "\n"))

    n_eps = 9 if quick else 41
    eps = np.concatenate([[0.0], np.logspace(-3, 1, n_eps - 1)])
    r_crits = [1.0, 1.07, 1.5] if quick else [1.0, 1.05, 1.07, 1.1, 1.2, 1.5, 2.0]
    for dim in (2, 3):
        for model in ("minimal", "extended"):
            for measure in ("paper", "flux"):
                say(f"table D={dim} {model} {measure}")
                name = f"kse_D{dim}_{model}_{measure}.csv"
                written.append(write_text(out / "tables" / name,
                                          kse_table(dim, model, measure, eps, r_crits)))

    written += simulation_figures(out, quick=quick, progress=say)

    manifest = {"wetgas": wetgas.__version__, "quick": quick,
                "wall_s": round(time.perf_counter() - t0, 2),
                "files": [str(p.relative_to(out)) for p in written]}
    written.append(write_text(out / "manifest.json", json.dumps(manifest, indent=2) + "\n"))
    return written
