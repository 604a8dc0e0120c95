"""figures.assumptions draws a small stored result (no simulation in the test)."""

from __future__ import annotations

import numpy as np

from wetgas.analysis.chaos import free_distance_pdf_prediction
from wetgas.figures.assumptions import b_chain, collision_ensemble
from wetgas.figures.base import save
from wetgas.theory.pair import free_distance_pdf


def test_collision_ensemble_figure(tmp_path, figure_problems):
    x = np.linspace(0.05, 3.95, 40)
    hist = {"x": x.tolist(), "pdf": (1.2 * np.exp(-1.2 * x)).tolist(),
            "pdf_paper": free_distance_pdf(x, 2, "paper").tolist(),
            "pdf_collision": free_distance_pdf_prediction(x, 2, n_nodes=16).tolist(),
            "label": "test"}
    scan = [{"dim": d, "density": n, "n": 50 * d, "warmup": 1000 * d,
             "mean_ln_xi_over_l": -0.8 + n, "mean_ln_xi_over_l_error": 0.002, "chaos": -0.83,
             "paper": -1.016} for d in (2, 3) for n in (0.01, 0.1)]
    fig = collision_ensemble({"histogram": hist, "density_scan": scan,
                              "params": {"collisions": 777, "seed": 4, "thermostat": "none"}})
    assert len(fig.axes) == 2
    assert figure_problems(fig) == []
    footer = next(t.get_text() for t in fig.texts if t.get_gid() == "provenance")
    for words in ("D = 2: N = 100 (warm-up 2,000", "D = 3: N = 150", "777 collisions",
                  "no thermostat"):
        assert words in footer.replace("\n", " "), words
    paths = save(fig, tmp_path, "fig_assumptions")
    assert all(p.stat().st_size > 1000 for p in paths)


def test_b_chain_figure(tmp_path, figure_problems):
    pts = [{"density": x, "B": 0.66 + x, "B_error": 0.004} for x in (1e-3, 0.03)]
    result = {"kac": pts, "edmd": pts[1:], "edmd_n": 36, "theory": {"paper": -0.528,
              "best": -0.44}, "literature": {"B": 0.679, "source": "test"},
              "params": {"n": 36, "collisions": 500, "seed": 1},
              "edmd_params": {"thermostat": "rescale", "collisions": 900, "transient": 90,
                              "seed": 5}}
    fig = b_chain(result)
    labels = [t for ax in fig.axes for t in ax.get_legend_handles_labels()[1]]
    assert len(labels) == 5 and all(labels)
    assert figure_problems(fig) == []
    footer = next(t.get_text() for t in fig.texts if t.get_gid() == "provenance")
    assert "500 collisions" in footer and "900 collisions" in footer.replace("\n", " ")
    assert "identity" in footer  # the rescaling thermostat on dry disks, explained
    # the broken axis: each panel's range holds its own values, not the gap between them
    up, dn = fig.axes
    assert up.get_ylim()[0] > 0.5 and dn.get_ylim()[1] < 0
    paths = save(fig, tmp_path, "fig_b_chain")
    assert all(p.stat().st_size > 1000 for p in paths)
