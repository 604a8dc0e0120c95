"""Errors raised by wetgas, and small validators that name the parameter."""

from __future__ import annotations

import math

import numpy as np


class WetgasError(Exception):
    """Base class of every error wetgas raises on purpose."""


class ParameterError(WetgasError, ValueError):
    """A parameter has a value outside its allowed range."""

    def __init__(self, name: str, value, allowed: str):
        self.name, self.value, self.allowed = name, value, allowed
        super().__init__(f"invalid {name} = {value!r}: allowed is {allowed}")


def check_finite(name: str, value) -> None:
    """Raise :class:`ParameterError` naming ``name`` unless every element is finite."""
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ParameterError(name, value, "a finite number (no NaN or inf)")


def check_range(name: str, value, lo=-math.inf, hi=math.inf, *, lo_open=False, hi_open=False,
                allow_inf=False):
    """Check lo <= value <= hi elementwise (open ends if asked) and return the value.

    NaN is always rejected; +-inf only if ``allow_inf``.
    """
    arr = np.asarray(value, dtype=float)
    # without allow_inf an infinite end is excluded, and the message says so
    allowed = _describe(lo, hi, lo_open or (not allow_inf and lo == -math.inf),
                        hi_open or (not allow_inf and hi == math.inf))
    if not allow_inf:
        allowed = "a finite number in " + allowed
    if np.any(np.isnan(arr)) or (not allow_inf and np.any(np.isinf(arr))):
        raise ParameterError(name, value, allowed)
    bad = (arr <= lo) if lo_open else (arr < lo)
    bad |= (arr >= hi) if hi_open else (arr > hi)
    if np.any(bad):
        raise ParameterError(name, value, allowed)
    return value


def check_dimension(D) -> int:
    """The spatial dimension as an int; :class:`ParameterError` unless an integer D >= 2."""
    if isinstance(D, bool) or int(D) != D or D < 2:
        raise ParameterError("dim", D, "an integer dimension D >= 2")
    return int(D)


def _describe(lo, hi, lo_open, hi_open) -> str:
    left = "(" if lo_open else "["
    right = ")" if hi_open else "]"
    return f"{left}{lo:g}, {hi:g}{right}"


class InelasticCollapse(WetgasError):
    """Inelastic hard spheres collided infinitely often in a finite time.

    The event-driven dynamics has no continuation past that instant.  The message says
    how far the run got and how to avoid it (``elastic_speed``).
    """


class NoCollisions(WetgasError):
    """A run with an event log makes events but not the core collisions it counts.

    Its log would fill the memory before the run ends (an isolated bound pair whose
    impact parameter exceeds sigma reflects at r_crit for ever without touching).
    """
