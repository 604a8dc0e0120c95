"""One function per figure; ``render`` writes them all (PNG and PDF) in the packaged style.

Figure functions return a matplotlib Figure and compute nothing heavy beyond the theory
curves they show.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from pathlib import Path

from wetgas.errors import ParameterError

# name -> (module, function, caption)
FIGURES: dict[str, tuple[str, str, str]] = {
    "fig1_force_laws": ("twobody", "force_laws",
                        "Radial bridge forces after contact (Minimal, Extended, Willett)."),
    "fig2_effective_potential": ("twobody", "effective_potential",
                                 "Effective potentials at critical/bound/scattering b; "
                                 "right: the v_crit(b) plane."),
    "fig_relative_motion": ("twobody", "relative_motion",
                            "Relative motion for (a) sticking and (b) scattering."),
    "fig_xi_distribution": ("theory", "xi_distribution",
                            "P(x_i) of colliding pairs against an exponential of equal mean."),
    "fig_delta_A": ("theory", "delta_a",
                    "Increase Delta A_D = P_bound/2 of the leading KSE coefficient."),
    "fig_B2": ("theory", "b2_coefficient", "The coefficient B_2 of the density expansion."),
    "fig_hks_density": ("theory", "hks_density",
                        "2D KS entropy per collision versus density, three bridge energies."),
}


def figure_function(name: str) -> Callable:
    """The function that draws the figure ``name`` (a key of ``FIGURES``)."""
    if name not in FIGURES:
        raise ParameterError("figure", name, "one of " + ", ".join(FIGURES))
    module, func, _ = FIGURES[name]
    return getattr(import_module(f"wetgas.figures.{module}"), func)


def render(out_dir, only=None, progress=None) -> list[Path]:
    """Render the named figures (default: all) into ``out_dir``; return the written paths."""
    from wetgas.figures.base import save

    names = list(only) if only else list(FIGURES)
    for name in names:
        figure_function(name)  # validate every name before writing anything
    written: list[Path] = []
    for name in names:
        if progress:
            progress(f"figure {name}")
        written += save(figure_function(name)(), Path(out_dir), name)
    return written
