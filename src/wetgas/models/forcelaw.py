"""Capillary force laws in physical units, the bridge energy, and the restitution law.

The paper's Eq. (2) (Willett et al., Langmuir 16, 9396 (2000); Herminghaus, Adv. Phys. 54,
221 (2005)) for two equal spheres of diameter sigma joined by a bridge of volume V:

    F(s) = pi gamma sigma cos(theta_w) / (1 + 0.74 s_hat + 1.25 s_hat^2),
    s_hat = s sqrt(sigma / V),

s the surface separation.  (With R = sigma / 2 and s sqrt(R / V) this is Herminghaus'
1 + 1.05 s' + 2.5 s'^2: 1.05 / sqrt(2) = 0.742, 2.5 / 2 = 1.25.)  The bridge ruptures at
s_crit = V^(1/3) to leading order (the paper) or (1 + theta_w / 2) V^(1/3) (Lian, Thornton,
Adams, J. Colloid Interface Sci. 161, 138 (1993)), and the energy it dissipates is
E_loss = int_0^{s_crit} F ds.

Units: SI or any consistent system (gamma in energy / area, lengths, volume = length^3;
force = gamma * length, energy = gamma * length^2).  Angles in radians.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy import integrate

from wetgas.errors import ParameterError, check_range
from wetgas.models.bridge import BridgeModel

__all__ = [
    "WILLETT_A1",
    "WILLETT_A2",
    "bridge_energy",
    "energy_restitution",
    "restitution",
    "rupture_distance",
    "v_loss",
    "willett_bridge_energy",
    "willett_force",
    "willett_model",
]

WILLETT_A1 = 0.74  #: linear coefficient of the paper's Eq. (2)
WILLETT_A2 = 1.25  #: quadratic coefficient of the paper's Eq. (2)


def _check_bridge(surface_tension, contact_angle, volume, diameter):
    check_range("surface_tension", surface_tension, 0.0, lo_open=True)
    check_range("contact_angle", contact_angle, 0.0, 0.5 * np.pi, hi_open=True)
    check_range("volume", volume, 0.0, lo_open=True)
    check_range("diameter", diameter, 0.0, lo_open=True)


def willett_force(s, *, surface_tension, contact_angle, volume, diameter,
                  a1=WILLETT_A1, a2=WILLETT_A2):
    """Attractive capillary force of the paper's Eq. (2) at surface separation s.

    Parameters
    ----------
    s : array_like
        Surface separation, s >= 0 (length).
    surface_tension : float
        gamma > 0 (energy / area).
    contact_angle : float
        Wetting angle theta_w in [0, pi/2), radians.
    volume : float
        Bridge volume V > 0 (length^3).
    diameter : float
        Sphere diameter sigma > 0 (length).
    a1, a2 : float
        The denominator's coefficients (default 0.74 and 1.25, the paper's).

    Returns
    -------
    ndarray
        F >= 0 (force = energy / length), attractive.
    """
    _check_bridge(surface_tension, contact_angle, volume, diameter)
    check_range("s", s, 0.0)
    s_hat = np.asarray(s, dtype=float) * np.sqrt(diameter / volume)
    f0 = np.pi * surface_tension * diameter * np.cos(contact_angle)
    return f0 / (1.0 + a1 * s_hat + a2 * s_hat * s_hat)


def rupture_distance(volume, contact_angle=0.0, *, refined=False):
    """Rupture separation s_crit of a bridge of volume V (length).

    ``refined=False``: V^(1/3) (leading order, the paper); ``refined=True``:
    (1 + theta_w / 2) V^(1/3) (Lian, Thornton, Adams 1993), theta_w in radians.
    """
    check_range("volume", volume, 0.0, lo_open=True)
    check_range("contact_angle", contact_angle, 0.0, 0.5 * np.pi, hi_open=True)
    base = np.cbrt(np.asarray(volume, dtype=float))
    return (1.0 + 0.5 * np.asarray(contact_angle, dtype=float)) * base if refined else base


def bridge_energy(force: Callable, s_crit: float, *, rtol: float = 1e-12) -> float:
    """E_loss = int_0^{s_crit} F(s) ds by adaptive quadrature, for any force law.

    Parameters
    ----------
    force : callable
        F(s) of the surface separation (any consistent units).
    s_crit : float
        Rupture separation, s_crit >= 0.
    rtol : float
        Relative tolerance of :func:`scipy.integrate.quad`.

    Returns
    -------
    float
        The work done by the bridge between contact and rupture (force * length).
    """
    if not callable(force):
        raise ParameterError("force", force, "a callable F(s)")
    check_range("s_crit", s_crit, 0.0)
    val, _ = integrate.quad(lambda s: float(force(s)), 0.0, float(s_crit),
                            epsabs=0.0, epsrel=rtol, limit=200)
    return val


def _quadratic_antiderivative(u, a1, a2):
    """int_0^u du' / (1 + a1 u' + a2 u'^2), for a2 > 0 (arctan or atanh form)."""
    disc = a1 * a1 - 4.0 * a2
    if disc < 0.0:
        k = np.sqrt(-disc)
        return 2.0 / k * (np.arctan((2.0 * a2 * u + a1) / k) - np.arctan(a1 / k))
    if disc == 0.0:
        return 2.0 / a1 - 2.0 / (2.0 * a2 * u + a1)
    k = np.sqrt(disc)
    # 1 + a1 u + a2 u^2 > 0 for u >= 0 with a1, a2 > 0: both roots negative
    return 2.0 / k * (np.arctanh(k / (2.0 * a2 * u + a1)) - np.arctanh(k / a1)) * -1.0


def willett_bridge_energy(*, surface_tension, contact_angle, volume, diameter, s_crit,
                          a1=WILLETT_A1, a2=WILLETT_A2):
    """E_loss of the paper's Eq. (2) from its closed-form antiderivative (energy).

    E_loss = (F0 / k) int_0^{k s_crit} du / (1 + a1 u + a2 u^2),  k = sqrt(sigma / V),
    F0 = pi gamma sigma cos(theta_w); the integral is an arctan for a1^2 < 4 a2 (the
    paper's coefficients) and an atanh otherwise.
    """
    _check_bridge(surface_tension, contact_angle, volume, diameter)
    check_range("s_crit", s_crit, 0.0)
    check_range("a1", a1, 0.0, lo_open=True)
    check_range("a2", a2, 0.0, lo_open=True)
    k = np.sqrt(diameter / volume)
    f0 = np.pi * surface_tension * diameter * np.cos(contact_angle)
    return f0 / k * _quadratic_antiderivative(k * np.asarray(s_crit, dtype=float), a1, a2)


def willett_model(*, surface_tension, contact_angle, volume, diameter, refined=False):
    """The Willett-law bridge as a :class:`BridgeModel` ('custom') plus its E_loss.

    Parameters
    ----------
    surface_tension, contact_angle, volume, diameter : float
        As in :func:`willett_force`.
    refined : bool
        Rupture distance of Lian et al. instead of the leading order V^(1/3).

    Returns
    -------
    model : BridgeModel
        kind 'custom', r_crit = 1 + s_crit / sigma, force f(s) with s in units of sigma.
    E_loss : float
        Bridge energy in the input's energy unit.
    """
    _check_bridge(surface_tension, contact_angle, volume, diameter)
    s_crit = float(rupture_distance(volume, contact_angle, refined=refined))
    kw = dict(surface_tension=surface_tension, contact_angle=contact_angle, volume=volume,
              diameter=diameter)

    def force(s_reduced):
        return willett_force(np.asarray(s_reduced, dtype=float) * diameter, **kw)

    model = BridgeModel("custom", 1.0 + s_crit / diameter, force=force)
    return model, float(willett_bridge_energy(s_crit=s_crit, **kw))


def v_loss(E_loss, mass=1.0):
    """Relative speed v_loss = sqrt(4 E_loss / m) of the bridge energy (reduced mass m/2)."""
    check_range("E_loss", E_loss, 0.0)
    check_range("mass", mass, 0.0, lo_open=True)
    return np.sqrt(4.0 * np.asarray(E_loss, dtype=float) / mass)


def restitution(w):
    """Velocity restitution |v_f| / |v_i| = sqrt(1 - 1/w^2) of a scattering pair, w >= 1.

    This is the paper's Eq. (ResKoeff) as printed (a ratio of speeds); the text there calls
    eps = E_f / E_i, which is :func:`energy_restitution` = eps^2.
    """
    check_range("w", w, 1.0, allow_inf=True)
    w = np.asarray(w, dtype=float)
    return np.sqrt(1.0 - 1.0 / (w * w))


def energy_restitution(w):
    """Energy ratio E_f / E_i = 1 - 1/w^2 of a scattering pair, w = v / v_loss >= 1."""
    check_range("w", w, 1.0, allow_inf=True)
    w = np.asarray(w, dtype=float)
    return 1.0 - 1.0 / (w * w)
