"""Hysteretic liquid-bridge models (the Capillary Model) in reduced units.

Reduced units throughout this module: lengths in the particle diameter sigma, energies in
the bridge energy E_loss, relative speeds in v_loss (E_loss = m v_loss^2 / 4, the reduced
mass being m / 2).

A bridge forms at the first contact (centre distance r = 1) and pulls the pair together
until r = r_crit, where it ruptures.  After the contact the pair moves in the hysteretic
potential  phi(r) / E_loss = -g(r)  for 1 <= r <= r_crit, with the *depth profile*

    g(r) = int_r^{r_crit} f(r') dr' / int_1^{r_crit} f(r') dr',   g(1) = 1,  g(r_crit) = 0,

where f is the attractive radial force (f > 0 pulls together).  Before the first contact
the potential is the constant -1 (the paper's Eq. (potential)), so the asymptotic energy of
the relative motion is w^2 - 1 in units of E_loss, w = v / v_loss.

Models
------
minimal
    constant force (Minimal Capillary Model): g = (r_c - r) / (r_c - 1)
extended
    force falling linearly to zero (Extended model): g = ((r_c - r) / (r_c - 1))^2
squarewell
    all the force at r_c (a delta function): g = 1 on [1, r_c), 0 at r_c.  This is the
    hysteretic square well run by the event-driven engine; it has the Minimal model's
    v_crit and final speed but free flight inside the bridge.
custom
    any attractive force law f(s) of the surface separation s = r - 1 (e.g. the
    Willett-type law of :mod:`wetgas.models.forcelaw`), tabulated and normalised.

All models coincide in the short-bridge limit r_crit -> 1.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from wetgas.errors import ParameterError, check_range

MODELS = ("minimal", "extended", "squarewell", "custom")


@dataclass(frozen=True)
class BridgeModel:
    """A hysteretic bridge: its kind, rupture distance and (for ``custom``) force law.

    Parameters
    ----------
    kind : {'minimal', 'extended', 'squarewell', 'custom'}
    r_crit : float
        Rupture centre distance in units of sigma, ``r_crit >= 1``.
    force : callable, optional
        For ``custom`` only: attractive radial force f(s) > 0 as a function of the surface
        separation s = r - 1 (any units: it is normalised so that the work equals E_loss).
    """

    kind: str
    r_crit: float
    force: Callable[[np.ndarray], np.ndarray] | None = field(default=None, compare=False)
    _table: tuple | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        if self.kind not in MODELS:
            raise ParameterError("model", self.kind, "one of " + ", ".join(MODELS))
        check_range("r_crit", self.r_crit, 1.0)
        object.__setattr__(self, "r_crit", float(self.r_crit))
        if self.kind == "custom":
            if self.force is None:
                raise ParameterError("force", None, "a callable f(s) for the custom model")
            if self.r_crit == 1.0:
                raise ParameterError("r_crit", self.r_crit, "> 1 for a custom force law")
            object.__setattr__(self, "_table", _tabulate(self.force, self.r_crit))
        elif self.force is not None:
            raise ParameterError("force", self.force, "None unless model is 'custom'")

    # -- profile -------------------------------------------------------------------------
    @property
    def zero_range(self) -> bool:
        """True in the short-bridge limit r_crit = 1, where all models coincide."""
        return self.r_crit == 1.0

    def depth(self, r):
        """Depth profile g(r) = -phi(r) / E_loss of the bridged pair, r in [1, r_crit]."""
        r = np.asarray(r, dtype=float)
        rc = self.r_crit
        if self.zero_range:
            return np.where(r < rc, 1.0, 0.0)
        x = np.clip((rc - r) / (rc - 1.0), 0.0, 1.0)
        if self.kind == "minimal":
            return x
        if self.kind == "extended":
            return x * x
        if self.kind == "squarewell":
            return np.where(r < rc, 1.0, 0.0)
        return _tail_work(np.clip(r, 1.0, rc), *self._table)

    def force_reduced(self, r):
        """Attractive radial force f(r) in units of E_loss / sigma (so int_1^r_c f dr = 1).

        For the square well the force is a delta function at r_crit; this returns 0.
        """
        r = np.asarray(r, dtype=float)
        rc = self.r_crit
        inside = (r >= 1.0) & (r <= rc)
        if self.zero_range or self.kind == "squarewell":
            return np.zeros_like(r)
        if self.kind == "minimal":
            return np.where(inside, 1.0 / (rc - 1.0), 0.0)
        if self.kind == "extended":
            return np.where(inside, 2.0 * (rc - r) / (rc - 1.0) ** 2, 0.0)
        grid, _, fvals = self._table
        return np.where(inside, np.interp(r, grid, fvals), 0.0)

    def contact_force(self) -> float:
        """f(1): the reduced force at contact (used for limits at b = sigma)."""
        if self.zero_range or self.kind == "squarewell":
            return 0.0
        return float(self.force_reduced(1.0))


def minimal(r_crit: float) -> BridgeModel:
    """Minimal Capillary Model: constant force between contact and rupture."""
    return BridgeModel("minimal", r_crit)


def extended(r_crit: float) -> BridgeModel:
    """Extended Capillary Model: force falling linearly to zero at r_crit."""
    return BridgeModel("extended", r_crit)


def square_well(r_crit: float) -> BridgeModel:
    """Hysteretic square well (all the bridge force at r_crit), as run by the EDMD engine."""
    return BridgeModel("squarewell", r_crit)


def from_force_law(force: Callable, r_crit: float) -> BridgeModel:
    """A bridge with any attractive force law f(s), s = r - sigma the surface separation."""
    return BridgeModel("custom", r_crit, force=force)


def model_from_name(name: str, r_crit: float) -> BridgeModel:
    """Build a built-in model by name ('minimal', 'extended', 'squarewell')."""
    builders = {"minimal": minimal, "extended": extended, "squarewell": square_well}
    if name not in builders:
        raise ParameterError("model", name, "one of " + ", ".join(builders))
    return builders[name](r_crit)


def _tabulate(force, r_crit, n=4097):
    """Tabulate f on a fine grid; g is the exact tail work of its piecewise-linear interpolant.

    force_reduced interpolates f linearly between the nodes, so g must be the integral of
    that interpolant (trapezoidal at the nodes, quadratic in between, see _tail_work):
    then -dg/dr = f exactly and the bridged motion conserves energy to rounding.
    """
    r = np.linspace(1.0, r_crit, n)
    f = np.asarray(force(r - 1.0), dtype=float) * np.ones_like(r)
    if not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ParameterError("force", force, "finite and attractive (f(s) >= 0) on [0, s_crit]")
    cell = 0.5 * (f[1:] + f[:-1]) * np.diff(r)
    work_from_r = np.concatenate([np.cumsum(cell[::-1])[::-1], [0.0]])
    total = work_from_r[0]
    if total <= 0:
        raise ParameterError("force", force, "a law that does positive work over the bridge")
    return r, work_from_r / total, f / total


def _tail_work(r, grid, gvals, fvals):
    """g(r) = int_r^{r_crit} f for f linear between the nodes (exact for the interpolant)."""
    h = (grid[-1] - grid[0]) / (grid.size - 1)
    k = np.clip(((r - grid[0]) / h).astype(int), 0, grid.size - 2)
    x = r - grid[k]
    slope = (fvals[k + 1] - fvals[k]) / (grid[k + 1] - grid[k])
    return gvals[k] - (fvals[k] * x + 0.5 * slope * x * x)
