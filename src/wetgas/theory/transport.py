"""Chapman–Enskog transport coefficients of the dry and the dilute wet gas, D = 2 and 3.

Units sigma = m = k_B = 1; every coefficient is given at temperature T (it scales as
sqrt(T); D also as 1/n).

Dry hard spheres and disks: :func:`enskog`
------------------------------------------
First Sonine order of Enskog's theory in D dimensions (elastic limit of Garzó & Dufty,
Phys. Rev. E 59, 5895 (1999); D = 3: Chapman & Cowling ch. 16; D = 2: Gass, J. Chem. Phys.
54, 1898 (1971)), with y = 2^(D-1) phi chi (so 1 + y = p / (n T), chi from
:func:`wetgas.sim.observables.contact_value`):

    D_E   = D_0 / chi,                  D_0   = D Gamma(D/2) / (4 pi^((D-1)/2) n) sqrt(T)
    eta_E = eta_0 [(1 + 2y/(D+2))^2 / chi + D/(D+2) * zeta_E / eta_0]
    zeta_E = eta_0 2^(2D+2) phi^2 chi / (pi (D+2))
    kappa_E = kappa_0 [(1 + 3y/(D+2))^2 / chi + 2^(2D+2) (D-1) phi^2 chi / (pi (D+2)^2)]
    eta_0 = (D+2) Gamma(D/2) / (8 pi^((D-1)/2)) sqrt(T),   kappa_0 = D(D+2)/(2(D-1)) eta_0

The dilute limits (chi = 1, phi = 0) are the first Sonine Chapman–Enskog values; the
exact (infinite-order) dilute coefficients are larger by the factors of
:data:`SONINE_FACTORS`, which :func:`dilute` recomputes from the collision integrals.

Dilute gas from two-body scattering: :func:`dilute`
---------------------------------------------------
The matrix elements of the linearised collision operator in the weak form, valid for the
inelastic scattering cycles of the wet gas too,

    <psi, phi> = 1/2 < |g| Int dsigma (phi(c) + phi(c1)) (psi(c') + psi(c1') - psi(c) - psi(c1)) >,

are evaluated by quadrature: the centre-of-mass velocity G by Gauss–Hermite (the
integrands are polynomials in G), the impact parameter by Gauss–Legendre with the
package's scattering angle theta(b, w) (:func:`wetgas.models.orbits.scattering_angle`) and
outgoing speed g' = g sqrt(1 - 1/w^2), and the relative speed by Gauss–Laguerre-like
nodes in u = g / 2.  Sonine polynomials up to order ``order`` give the standard
Chapman–Enskog hierarchy; order 1 reproduces the closed forms above (an independent
check), order 2 the second approximation.  Bound orbits (w < w_crit(b)) do not separate
in the two-body problem: they are left out of the cross-sections and their probability is
reported (the theory assumes it is small).
"""

from __future__ import annotations

import math

import numpy as np

from wetgas.errors import ParameterError, check_dimension, check_range

__all__ = ["enskog", "dilute_first_sonine", "SONINE_FACTORS", "dilute"]

#: Exact / first-Sonine ratio of the dilute hard-sphere coefficients (D = 3, Chapman &
#: Cowling, The Mathematical Theory of Non-Uniform Gases, 3rd ed., 1970, sections 10.21,
#: 16.5: eta 1.016, kappa 1.025, self-diffusion 1.019); recomputed by :func:`dilute`.
SONINE_FACTORS = {3: {"shear_viscosity": 1.016, "thermal_conductivity": 1.025,
                      "self_diffusion": 1.019}}


def _unit_volume(D: int) -> float:
    return math.pi ** (D / 2) / math.gamma(D / 2 + 1)


def dilute_first_sonine(dim: int, density: float = 1.0, temperature: float = 1.0) -> dict:
    """First-Sonine Chapman–Enskog coefficients of dilute hard spheres (D = 3) or disks.

    Returns
    -------
    dict
        ``self_diffusion`` (at ``density``), ``shear_viscosity``,
        ``thermal_conductivity``, ``bulk_viscosity`` (0).
    """
    D = check_dimension(dim)
    if D not in (2, 3):
        raise ParameterError("dim", dim, "2 or 3")
    check_range("density", density, 0.0, lo_open=True)
    check_range("temperature", temperature, 0.0, lo_open=True)
    s = math.sqrt(temperature)
    eta0 = (D + 2) * math.gamma(D / 2) / (8.0 * math.pi ** ((D - 1) / 2)) * s
    d0 = D * math.gamma(D / 2) / (4.0 * math.pi ** ((D - 1) / 2) * density) * s
    return {"self_diffusion": d0, "shear_viscosity": eta0,
            "thermal_conductivity": D * (D + 2) / (2.0 * (D - 1)) * eta0,
            "bulk_viscosity": 0.0}


def enskog(dim: int, density: float, chi: float, temperature: float = 1.0) -> dict:
    """Enskog's coefficients of hard spheres / disks at first Sonine order (module doc).

    Parameters
    ----------
    dim : {2, 3}
    density : float
        n sigma^D > 0 (packing fraction below 1).
    chi : float
        Pair correlation at contact, >= 1 (Carnahan–Starling in 3-D, Henderson in 2-D:
        :func:`wetgas.sim.observables.contact_value`).
    temperature : float

    Returns
    -------
    dict
        ``self_diffusion``, ``shear_viscosity``, ``bulk_viscosity``,
        ``thermal_conductivity``, ``compressibility_factor`` (p / n T = 1 + 2^(D-1) phi
        chi), ``chi``, ``phi``.
    """
    D = check_dimension(dim)
    d0 = dilute_first_sonine(D, density, temperature)
    check_range("chi", chi, 1.0)
    phi = density * _unit_volume(D) / 2.0**D
    y = 2.0 ** (D - 1) * phi * chi
    eta0, kap0 = d0["shear_viscosity"], d0["thermal_conductivity"]
    zeta = eta0 * 2.0 ** (2 * D + 2) * phi**2 * chi / (math.pi * (D + 2))
    eta = eta0 * (1.0 + 2.0 * y / (D + 2)) ** 2 / chi + D / (D + 2) * zeta
    kap = kap0 * ((1.0 + 3.0 * y / (D + 2)) ** 2 / chi
                  + 2.0 ** (2 * D + 2) * (D - 1) * phi**2 * chi / (math.pi * (D + 2) ** 2))
    return {"self_diffusion": d0["self_diffusion"] / chi, "shear_viscosity": eta,
            "bulk_viscosity": zeta, "thermal_conductivity": kap,
            "compressibility_factor": 1.0 + y, "chi": chi, "phi": phi}


# -- the dilute gas from two-body scattering ---------------------------------------------
def _cross_section_solid(D: int) -> float:
    """Omega with dsigma = Omega b^(D-2) db: 2 (D = 2, both sides of the axis), 2 pi (3)."""
    return 2.0 if D == 2 else 2.0 * math.pi


def _hermite_cloud(D: int, n: int):
    """Nodes (P, D) and weights (P,) of N(0, I/2) in D dimensions (product Gauss–Hermite,
    exact for polynomials of degree <= 2 n - 1 in each component)."""
    x, w = np.polynomial.hermite.hermgauss(n)
    grids = np.meshgrid(*([x] * D), indexing="ij")
    wts = np.meshgrid(*([w] * D), indexing="ij")
    nodes = np.stack([g.reshape(-1) for g in grids], axis=1)
    weights = np.prod(np.stack([g.reshape(-1) for g in wts], axis=1), axis=1) / math.pi ** (D / 2)
    return nodes, weights


def _sonine(p: int, a: float, x):
    from scipy.special import eval_genlaguerre

    return eval_genlaguerre(p, a, x)


def _speed_rule(D: int, eps: float, n: int, s_max: float = 7.0):
    """Nodes s and weights of the relative-speed average over u = g / 2 with density
    2 u^(D-1) e^(-u^2) / Gamma(D/2), written in s = sqrt(u^2 - eps) (the outgoing
    u' = s of a scattering cycle): u^(D-1) du = u^(D-2) s ds."""
    x, w = np.polynomial.legendre.leggauss(n)
    s = 0.5 * s_max * (x + 1.0)
    ws = 0.5 * s_max * w
    u = np.sqrt(eps + s * s)
    return s, u, ws * 2.0 * u ** (D - 2) * s * np.exp(-u * u) / math.gamma(D / 2)


def dilute(dim: int, eps: float = 0.0, rcrit: float = 1.1, model: str = "squarewell",
           order: int = 2, density: float = 1.0, n_speed: int = 64, n_b: int = 40,
           n_hermite: int = 8) -> dict:
    """Chapman–Enskog coefficients of the dilute gas from its two-body scattering.

    The collision integrals of the module docstring are evaluated with the package's
    scattering angle theta(b, w) (dry: w = inf, theta = pi - 2 arcsin b) for the
    scattering cycles b < b_crit(w) of a capture at contact; the outgoing relative speed
    is g' = 2 sqrt(u^2 - eps) (the bridge's E_loss is lost, eps = E_loss / T).

    Parameters
    ----------
    dim : {2, 3}
    eps : float
        E_loss / T >= 0 (0: dry hard spheres / disks).
    rcrit : float
        r_crit > 1 (sigma) of the bridge (unused for eps = 0).
    model : {'squarewell', 'minimal', 'extended'}
        The bridge (the engine's ``minimal`` is the square well).
    order : int
        Sonine polynomials per coefficient, 1 to 4 (1: first Sonine approximation).
    density : float
        n sigma^D for the self-diffusion coefficient (D scales as 1/n).

    Returns
    -------
    dict
        ``self_diffusion``, ``shear_viscosity``, ``thermal_conductivity`` at T = 1
        (multiply by sqrt(T)); ``first_sonine`` (the same at order 1); ``dry_first_sonine``
        (the hard-sphere closed forms, :func:`dilute_first_sonine`); ``p_bound`` (the
        fraction of captures whose two-body orbit is bound, flux weighted); ``zeta_over_nu``
        (cooling rate over the Boltzmann collision frequency, eps / D: every capture ends
        in a rupture that loses E_loss); ``free_cooling`` (first Sonine D, eta with the
        cooling correction nT/(nu - zeta/2) of the homogeneous cooling state, Brey,
        Dufty, Kim & Santos, Phys. Rev. E 58, 4638 (1998)); ``rescale_thermostat`` (the
        same for a gas held at T by a velocity-proportional (Gaussian) heating, which
        the engine's rescaling kicks approximate: the kick multiplies a moment of degree
        k in v by f^k, so d P_xy/dt gains +zeta P_xy and the velocity +zeta/2 v, giving
        D = T / (nu_D - zeta/2) as in the HCS but eta = n T / (nu_eta - zeta)); ``dim``,
        ``eps``, ``rcrit``, ``model``, ``order``.
    """
    from wetgas.models.bridge import model_from_name
    from wetgas.models.critical import b_crit
    from wetgas.models.orbits import scattering_angle

    D = check_dimension(dim)
    if D not in (2, 3):
        raise ParameterError("dim", dim, "2 or 3")
    check_range("eps", eps, 0.0)
    if isinstance(order, bool) or int(order) != order or not 1 <= order <= 4:
        raise ParameterError("order", order, "an integer from 1 to 4")
    order = int(order)
    check_range("density", density, 0.0, lo_open=True)
    eps = float(eps)
    if eps > 0:
        check_range("rcrit", rcrit, 1.0, lo_open=True)
    if model == "minimal":
        model = "squarewell"
    if model not in ("squarewell", "extended"):
        raise ParameterError("model", model, "'squarewell' (= 'minimal') or 'extended'")
    bridge = model_from_name(model, float(rcrit) if eps > 0 else 1.5)
    s, u, wu = _speed_rule(D, eps, n_speed)
    w = u / math.sqrt(eps) if eps > 0 else np.full_like(u, np.inf)
    bc = np.asarray(b_crit(bridge, w), dtype=float)
    # b = b_c (1 - tau^2): smooth through the square-root end of theta at b_c
    x, wx = np.polynomial.legendre.leggauss(n_b)
    tau = 0.5 * (x + 1.0)
    b = bc[:, None] * (1.0 - tau[None, :] ** 2)
    wb = (0.5 * wx)[None, :] * 2.0 * bc[:, None] * tau[None, :]
    omega = _cross_section_solid(D)
    wb = wb * omega * b ** (D - 2)
    theta = scattering_angle(bridge, b, np.broadcast_to(w[:, None], b.shape))
    theta = np.nan_to_num(theta)  # b = b_c exactly sits on the edge (weight 0 there)
    g = 2.0 * u
    gp = 2.0 * s
    # every pair-average weight: speed density, |g|, dsigma
    weight = wu[:, None] * g[:, None] * wb
    Gn, Gw = _hermite_cloud(D, n_hermite)
    e1 = np.zeros(D)
    e1[0] = 1.0
    gvec = g[:, None, None, None] * e1  # (U, 1, 1, D)
    gpv = np.zeros(theta.shape + (D,))
    gpv[..., 0] = gp[:, None] * np.cos(theta)
    gpv[..., 1] = gp[:, None] * np.sin(theta)
    gpv = gpv[:, :, None, :]
    G = Gn[None, None, :, :]
    c, c1 = G + 0.5 * gvec, G - 0.5 * gvec
    cp, c1p = G + 0.5 * gpv, G - 0.5 * gpv
    W = weight[:, :, None] * Gw[None, None, :]

    vel = {"c": c, "c1": c1, "cp": cp, "c1p": c1p}
    half = {k: 0.5 * np.einsum("...d,...d->...", v, v) for k, v in vel.items()}
    ax, at = D / 2.0, D / 2.0 + 1.0
    son = {(k, a, p): _sonine(p, a, half[k]) for k in vel for a in (ax, at)
           for p in range(order + 1)}
    dots = {}
    for x_ in ("c", "c1"):
        for y_ in vel:
            dots[x_, y_] = np.einsum("...d,...d->...", vel[x_], vel[y_])

    def pair(x_, y_, p, q, tensor):
        """phi_q(x) : psi_p(y): c S_(D/2)^(k) (vectors) or (c c)° S_(D/2+1)^(k) (tensors)."""
        if tensor:
            return (son[x_, at, q] * son[y_, at, p]
                    * (dots[x_, y_] ** 2 - 4.0 * half[x_] * half[y_] / D))
        return son[x_, ax, q] * son[y_, ax, p] * dots[x_, y_]

    def weak(p, q, tensor):
        """1/2 < |g| dsigma (phi_q(c) + phi_q(c1)) (Delta psi_p) >, sign making the
        elastic matrix positive."""
        f = sum(pair(xq, "cp", p, q, tensor) + pair(xq, "c1p", p, q, tensor)
                - pair(xq, "c", p, q, tensor) - pair(xq, "c1", p, q, tensor)
                for xq in ("c", "c1"))
        return -0.5 * float(np.sum(W * f))

    def tracer(p, q):
        return -float(np.sum(W * (pair("c", "cp", p, q, False) - pair("c", "c", p, q, False))))

    def solve(M, bvec):
        return float(bvec @ np.linalg.solve(M, bvec))

    def coefficients(N):
        Mv = np.array([[weak(p, q, True) for q in range(N)] for p in range(N)])
        Mv /= (D - 1) * (D + 2)
        Mk = np.array([[weak(p, q, False) for q in range(1, N + 1)]
                       for p in range(1, N + 1)]) / D
        Md = np.array([[tracer(p, q) for q in range(N)] for p in range(N)]) / D
        bv = np.zeros(N)
        bv[0] = 1.0
        bk = np.zeros(N)
        bk[0] = (D + 2) / 2.0
        return {"self_diffusion": solve(Md, bv) / density,
                "shear_viscosity": solve(Mv, bv),
                "thermal_conductivity": solve(Mk, bk)}

    first = coefficients(1)
    full = coefficients(order) if order > 1 else dict(first)
    # the fraction of captures that bind: flux-weighted share of b in (b_c, 1)
    flux_all = float(np.sum(wu * g * omega / (D - 1)))  # int_0^1 Omega b^(D-2) db
    flux_sc = float(np.sum(weight))
    nu_b = flux_all * density  # Boltzmann collision frequency n S_D <g>
    zeta_over_nu = eps / D
    zeta = zeta_over_nu * nu_b
    d_cool = first["self_diffusion"] / (1.0 - zeta * first["self_diffusion"] / 2.0)
    fc = {"self_diffusion": d_cool, "shear_viscosity": first["shear_viscosity"]
          / (1.0 - zeta * first["shear_viscosity"] / (2.0 * density))}
    gauss = {"self_diffusion": d_cool, "shear_viscosity": first["shear_viscosity"]
             / (1.0 - zeta * first["shear_viscosity"] / density)}
    return {"dim": D, "eps": eps, "rcrit": float(rcrit) if eps > 0 else None,
            "model": model if eps > 0 else "dry", "order": order, "density": density,
            **full, "first_sonine": first,
            "dry_first_sonine": dilute_first_sonine(D, density),
            "p_bound": 1.0 - flux_sc / flux_all, "zeta_over_nu": zeta_over_nu,
            "collision_frequency": nu_b, "free_cooling": fc, "rescale_thermostat": gauss}
