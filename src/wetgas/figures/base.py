"""Shared figure machinery: the packaged style, the line-style key, the provenance footer,
and atomic PNG + PDF output.

Every figure draws a line through :func:`line` or :func:`points` with one of the
:data:`KINDS`: the line style says *what a line is* (a measurement, a fit, the theory in
the paper's or in the flux measure, a literature value, ...) and means the same in every
figure; the colour is free and tells the parameter (E_loss/T, D, r_crit, a model).  Each
artist carries its kind as its ``gid``, so a test can check the key in every figure.
Every figure also carries a :func:`provenance` footer: what it was made from.
"""

from __future__ import annotations

import textwrap
from contextlib import contextmanager
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # figures are files; never need a screen
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from wetgas.io.atomic import atomic_path  # noqa: E402

STYLE = Path(__file__).with_name("wetgas.mplstyle")

#: PNG resolution (dots per inch): a 3.4-inch single-column figure is 1020 px wide.
PNG_DPI = 300

#: kind -> (what it is, its matplotlib style).  docs/figures.md shows the same table.
KINDS: dict[str, tuple[str, dict]] = {
    "data": ("measurement of this run (EDMD), error bars one standard error",
             {"ls": "none", "marker": "o"}),
    "kac": ("Kac process (Monte Carlo with molecular chaos), error bars one standard error",
            {"ls": "none", "marker": "s"}),
    "data_curve": ("measured curve of this run (EDMD), e.g. a running coefficient: thin "
                   "line with sparse circles", {"ls": "-", "lw": 0.9, "marker": "o",
                                                "ms": 2.0, "markevery": 0.1}),
    "fit": ("fit to the measurement", {"ls": ":", "lw": 1.3}),
    "theory": ("closed form without an ensemble choice (two-body, mean-field law)",
               {"ls": "-", "lw": 1.3}),
    "theory_paper": ("theory in the paper's measure (Maxwell-distributed pairs)",
                     {"ls": "--", "lw": 1.3}),
    "theory_flux": ("theory in the flux measure (pairs weighted by |g|, as collisions are)",
                    {"ls": "-.", "lw": 1.3}),
    "literature": ("published simulation, not these data: a broad light-grey band",
                   {"ls": "-", "lw": 4.0, "alpha": 0.5, "zorder": 0.5, "color": "0.6"}),
    "guide": ("reference line: zero, contact, an energy level", {"ls": "-", "lw": 0.6,
                                                                  "color": "0.6"}),
}
POINT_KINDS = ("data", "kac")
#: The theory's normalisation, h_KS / (N nu_enc), in words (the paper's nu).
NU_ENC = ("nu_enc = 2 (binary encounters) / (N t): every collision of a dry gas, the captures "
          "of a wet one (the repeated core collisions of a bound pair count once)")
#: The provenance phrase on every figure with error bars.
ERROR_BARS = "error bars one standard error; a bar not seen is shorter than its marker"


def _kind(kind: str) -> dict:
    if kind not in KINDS:
        raise KeyError(f"unknown line kind {kind!r}; one of {', '.join(KINDS)}")
    return KINDS[kind][1]


def line(kind: str, **kw) -> dict:
    """Keyword arguments of ``plot``/``axhline`` for a line of ``kind`` (colour, label,
    width may be given; the line style may not: it is the kind's)."""
    if kind in POINT_KINDS:
        raise KeyError(f"{kind!r} is drawn as points: use points()")
    if "ls" in kw or "linestyle" in kw:
        raise KeyError("the line style belongs to the kind; choose another kind")
    return {**_kind(kind), **kw, "gid": kind}


def points(ax, x, y, yerr=None, kind: str = "data", **kw):
    """Error-bar points of ``kind`` ('data' or 'kac') on ``ax``; returns the container.

    Markers, caps and bars are sized so that a bar shorter than the marker is the only
    invisible one (say so on the figure where that happens)."""
    if kind not in POINT_KINDS:
        raise KeyError(f"{kind!r} is a line: use line()")
    if {"marker", "fmt", "ls", "linestyle"} & set(kw):
        raise KeyError("the marker belongs to the kind; choose another kind or a colour")
    style_kw = {"ms": 4.0, "capsize": 2.5, "elinewidth": 1.0, "capthick": 1.0, **kw}
    cont = ax.errorbar(x, y, yerr=yerr, **_kind(kind), **style_kw)
    cont[0].set_gid(kind)
    return cont


def key(kind: str, **kw) -> Line2D:
    """A legend handle for ``kind`` (its own colour, else grey unless one is given)."""
    kw.setdefault("color", _kind(kind).get("color", "0.25"))
    if kind in POINT_KINDS:
        return Line2D([], [], ms=4.0, **_kind(kind), **kw)
    return Line2D([], [], **line(kind, **kw))


def provenance(fig, *parts: str, chars_per_inch: float = 22.0):
    """Put the footer 'what this figure was made from' under ``fig``; returns the Text.

    ``parts`` are short phrases (model, D, N, thermostat, run length, theory convention),
    built by the caller from the data the figure draws; they are joined with '; ' and
    wrapped to the figure's width, at the very bottom (below any :func:`bottom_legend`)."""
    text = "; ".join(p for p in parts if p)
    width = max(40, int(fig.get_figwidth() * chars_per_inch))
    wrapped = "\n".join(textwrap.wrap(text, width=width, break_on_hyphens=False))
    t = fig.text(0.005, 0.0, wrapped, ha="left", va="bottom", fontsize=6.2, color="0.25",
                 gid="provenance", linespacing=1.25)
    _stack_bottom(fig)
    return t


def bottom_legend(fig, handles, labels, **kw):
    """A figure legend under the axes (above the provenance footer); returns it."""
    kw = {"ncol": 1, "fontsize": 6.8, "frameon": False, "borderaxespad": 0.2, **kw}
    leg = fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.0),
                     bbox_transform=fig.transFigure, **kw)
    leg.set_gid("bottom_legend")
    _stack_bottom(fig)
    return leg


def _stack_bottom(fig):
    """Stack the footer and the bottom legends from the figure's lower edge up, and keep
    the constrained layout's axes above them.  Everything stays inside the figure, in
    figure coordinates with explicit anchors: the tight bounding box of the saved file
    then moves nothing onto anything."""
    renderer = fig.canvas.get_renderer()
    height = fig.get_figheight()
    y = 0.01  # inches from the lower edge
    stack = ([t for t in fig.texts if t.get_gid() == "provenance"]
             + [g for g in fig.legends if g.get_gid() == "bottom_legend"])
    for art in stack:
        if art.get_gid() == "provenance":
            art.set_position((0.005, y / height))
        else:
            art.set_bbox_to_anchor((0.5, y / height), transform=fig.transFigure)
        y += art.get_window_extent(renderer).height / fig.dpi + 0.03
    fig.get_layout_engine().set(rect=(0, y / height, 1, 1 - y / height))


def note(ax, text: str, x: float, y: float, **kw):
    """A conclusion the figure draws, written on the axes (axes coordinates)."""
    kw = {"ha": "left", "va": "top", "fontsize": 6.8, "color": "0.1", **kw}
    return ax.text(x, y, text, transform=ax.transAxes, gid="conclusion", **kw)


def theory_choices(choices: dict) -> str:
    """'paper measure, bound time paper, dimer paper' from a theory result's choices."""
    order = ("measure", "bound_time", "dimer", "t3", "c_eps")
    items = [(k, choices[k]) for k in order if k in choices]
    items += [(k, v) for k, v in choices.items() if k not in order and k != "convention"]
    words = [f"{v} measure" if k == "measure" else f"{k.replace('bound_time', 'bound time')} {v}"
             for k, v in items]
    return ", ".join(words)


def thermostat_text(name, *, every: str = "at fixed collision counts",
                    dry: bool = False) -> str:
    """What a thermostat name means, in words; ``dry``: some runs are dry and elastic,
    where the rescaling is the identity (and h_KS the same as without it)."""
    if name in (None, False, "", "none"):
        return "no thermostat"
    if name == "rescale":
        text = f"rescaling thermostat (velocities scaled back to T0 {every})"
        if dry:
            text += ("; on the dry, elastic runs it is the identity (energy is conserved), "
                     "h_KS the same as without it")
        return text
    if name == "andersen":
        return f"Andersen-like thermostat ({every})"
    return f"thermostat {name}"


@contextmanager
def style():
    """Use the packaged wetgas matplotlib style inside a ``with`` block."""
    with plt.style.context(str(STYLE)):
        yield


def save(fig, out_dir: Path, name: str, formats=("png", "pdf")) -> list[Path]:
    """Save ``fig`` as ``out_dir/name.<fmt>``, each written to a temp file and renamed.

    Saved inside the packaged style: colours 'C0', 'C1', ... resolve when drawn, so outside
    it they would take matplotlib's default cycle."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    with style():
        for fmt in formats:
            target = out_dir / f"{name}.{fmt}"
            with atomic_path(target) as tmp:
                fig.savefig(tmp, format=fmt, dpi=PNG_DPI)
            written.append(target)
    plt.close(fig)
    return written
