"""Shared fixtures.

``warm_engine`` (session scope, not autouse): request it in tests that run the EDMD
engine, so the numba kernels are compiled -- or loaded from the on-disk cache of
``wetgas._jit`` -- once per session, before the first timed or small test, instead of
inside whichever test happens to come first.
"""

from __future__ import annotations

import time

import pytest


@pytest.fixture(scope="session")
def warm_engine():
    """Run one tiny dry and one tiny wet simulation once per session.

    Returns
    -------
    dict
        ``seconds``: wall time of the warm-up (compilation, or cache load, included);
        ``dry``, ``wet``: the two summaries.
    """
    from wetgas.sim.quick import run_simulation

    t0 = time.perf_counter()
    dry = run_simulation(dim=3, n=32, phi=0.1, model="dry", collisions=100, seed=0)
    wet = run_simulation(dim=2, n=32, phi=0.1, model="extended", steps=2, eloss=0.5,
                         rcrit=1.1, collisions=100, seed=0)
    return {"seconds": time.perf_counter() - t0, "dry": dry, "wet": wet}


def _figure_problems(fig) -> list[str]:
    """What breaks the figure conventions of docs/figures.md in ``fig`` (empty: none).

    * exactly one provenance footer (``gid='provenance'``), not overlapping any axes or
      legend;
    * every line drawn with a kind of ``wetgas.figures.base.KINDS`` and in that kind's
      style (line style; marker for the point kinds);
    * a legend entry that names the flux measure, the paper's measure or convention, the
      literature, a fit, the Kac process or the EDMD shows that kind's style;
    * every error bar inside the axes' y range; no legend or note over a data point.
    """
    from matplotlib.container import ErrorbarContainer
    from matplotlib.lines import Line2D

    from wetgas.figures.base import KINDS, POINT_KINDS, style

    def ls(kind):
        return Line2D([], [], ls=KINDS[kind][1]["ls"]).get_linestyle()

    problems = []
    with style():
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        prov = [t for t in fig.texts if t.get_gid() == "provenance"]
        if len(prov) != 1 or len(prov[0].get_text()) < 40:
            problems.append(f"{len(prov)} provenance footers")
        legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
        boxes = [("legend", g.get_window_extent(renderer)) for g in legends]
        boxes += [("axes", ax.get_tightbbox(renderer)) for ax in fig.axes if ax.axison]
        for p in prov:
            ext = p.get_window_extent(renderer)
            for what, box in boxes:
                if ext.overlaps(box):
                    problems.append(f"provenance overlaps a {what}")
        for ax in fig.axes:
            conts = [c for c in ax.containers if isinstance(c, ErrorbarContainer)]
            caps = {id(c) for cont in conts for c in cont[1]}
            covers = [g.get_window_extent(renderer) for g in legends if g.axes is ax]
            covers += [t.get_window_extent(renderer) for t in ax.texts
                       if t.get_gid() == "conclusion"]
            lo, hi = sorted(ax.get_ylim())
            for ln in ax.lines:
                if id(ln) in caps:
                    continue
                kind = ln.get_gid()
                if kind not in KINDS:
                    problems.append(f"line {ln.get_label()!r} has no kind ({kind!r})")
                    continue
                if ln.get_linestyle() != ls(kind):
                    problems.append(f"{kind} line {ln.get_label()!r} drawn {ln.get_linestyle()}")
                if kind in POINT_KINDS:
                    if ln.get_marker() != KINDS[kind][1]["marker"]:
                        problems.append(f"{kind} points drawn with marker {ln.get_marker()}")
                    xy = ax.transData.transform(ln.get_xydata())
                    for box in covers:
                        if any(box.contains(x, y) for x, y in xy):
                            problems.append(f"a legend or note covers {kind} points")
            for cont in conts:
                for bars in cont[2]:
                    for seg in bars.get_segments():
                        ys = seg[:, 1]
                        if ys.min() < lo * (1 + 1e-9) - 1e-12 or ys.max() > hi:
                            problems.append(f"an error bar leaves the y range of "
                                            f"{ax.get_title()!r}")
        rules = (("flux measure", "theory_flux"), ("real collisions", "theory_flux"),
                 ("paper measure", "theory_paper"), ("paper's convention", "theory_paper"),
                 ("paper's Eq.", "theory_paper"), ("literature", "literature"),
                 ("fit ", "fit"), ("Kac process", "kac"), ("EDMD", "data"))
        for g in legends:
            for handle, text in zip(g.legend_handles, g.get_texts(), strict=True):
                label = text.get_text()
                if not isinstance(handle, Line2D):
                    continue
                kind = next((k for words, k in rules if words in label), None)
                if kind is None:
                    continue
                if kind in POINT_KINDS:
                    if handle.get_marker() != KINDS[kind][1]["marker"]:
                        problems.append(f"legend {label!r}: marker {handle.get_marker()}")
                elif handle.get_linestyle() != ls(kind):
                    problems.append(f"legend {label!r}: style {handle.get_linestyle()}, the "
                                    f"key's {kind} is {ls(kind)}")
    return problems


@pytest.fixture(scope="session")
def figure_problems():
    """The checker of the figure conventions (see :func:`_figure_problems`)."""
    return _figure_problems
