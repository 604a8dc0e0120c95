"""Self-diffusion, and the kinetic shear viscosity and thermal conductivity, of the wet Kac
process: the kinetic theory of transport with the bound cycles in.

The wet Kac process (:mod:`wetgas.analysis.kac_wet`) is the Boltzmann equation of the
Capillary Model's exact two-body dynamics: molecular-chaos contacts, every bridge running
its exact square-well cycle (cores at sigma, reflection or rupture at r_crit), bridged
grains hit by third grains, and with ``shielding=True`` the bridge partner's shadow.  Bound
pairs, their life and their break-up are in it at the kinetic level, which the dilute
Chapman–Enskog theory (:func:`wetgas.theory.transport.dilute`) leaves out.

Estimator
---------
Velocities are piecewise constant between the process' events, so each grain's
displacement x_i(t) = int v_i dt is exact.  The positions and velocities of all grains are
sampled every ``sample`` time units; for every lag l = 1 .. L (t = l * sample)

    D(t) = < v_i(t0) . (x_i(t0 + t) - x_i(t0)) > / D  =  (1/D) int_0^t C(s) ds

(C the tagged-grain velocity autocorrelation), averaged over grains and time origins, is
the running Green–Kubo integral, exactly (as the EDMD meter's ``D_gk``).  The same
samples give eta(t) = (n / (N T)) < J(t0) (G(t0 + t) - G(t0)) > with J the kinetic stress
and G = int J dt (exact: J is constant between events), and kappa(t) =
(n / (N D T^2)) < J^E(t0) . (G^E(t0 + t) - G^E(t0)) > with the heat current J^E.  D (eta,
kappa) is the mean of D(t) over the plateau window [t_max / 2, t_max], in each of
``blocks`` equal runs of collisions (a lag pair counts for the block in which it ends);
value and error are the mean and standard error of the blocks.

Heat current
------------
J^E = sum_i v_i e_i with e_i = v_i^2 / 2: the square well's potential is 0 inside the
well, as in the engine's ledger and the EDMD meter (docs/transport.md §1).  A capture
changes no energy; a bridge's cores and reflections move energy between its grains and
conserve it; a rupture loses E_loss from the two grains' kinetic energies, and the
thermostat puts it back into every grain (a kick multiplies J^E by f^3).  The process
conserves momentum and its kicks remove the mean velocity, so sum_i v_i = 0 and the
enthalpy term h sum_i v_i of the heat current vanishes.  Only the kinetic (convective)
current is here: the transfer of energy across a pair's separation at its events (sigma at
a contact or core, r_crit at a reflection or rupture), which the EDMD meter's Helfand
moment adds, is not.  At the Boltzmann level it is O(n sigma^D); docs/transport.md §7
derives what it does for a bound pair.

The thermostat
--------------
The process' rescaling thermostat (every ``kick_every`` collisions, default N // 4)
multiplies every velocity by f: the kicks are applied to the tracked velocities exactly
(their velocities come with the log), so D contains the thermostat's effect on C(t) (the
+zeta/2 v of docs/transport.md §2; +zeta for the stress, +3 zeta/2 for the heat
current), as the EDMD runs' D does.  As there, D is divided by
sqrt(T_mean / T0), T_mean = 2 <K> / (D (N - 1)) the time average over the run (T0 = 1).

Finite N
--------
The process conserves momentum, so a grain's velocity is anticorrelated with the others'
(mean -v_i / (N - 1)); D of N grains falls short of the Boltzmann value by about 0.7 / N
(measured in the dry 3-D process with repeat_pairs=True: 0.955, 0.977, 0.991,
1.004 +- 0.004 of Chapman–Enskog's at N = 16, 32, 64, 256; docs/transport.md §7).  No
correction is applied: N = 256 is the kinetic limit within its errors; a smaller N is the
value of that N.  eta and kappa fall short by about c / N, c = 1.4 and 4.9 (2-D), 0.7 and
4.1 (3-D) (the 1 / N extrapolation of docs/transport.md §7; kappa's is mostly the static
sixth velocity moment of a gas of fixed energy and momentum): compare them at equal N.
Units: sigma = m = 1, the contact rate S n |g| / N of the process (time as in the EDMD gas
at density n sigma^D).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wetgas._jit import jit
from wetgas.analysis.kac_wet import (
    C_CAPTURE,
    C_CONTACT_DRY,
    C_CORE,
    C_REFLECT,
    C_SHIELDED,
    WetKacProcess,
    check_parameters,
)
from wetgas.errors import ParameterError, check_range
from wetgas.tangent import _kernels as TK


@dataclass
class KacDiffusionResult:
    """Result of :func:`kac_self_diffusion` (sigma = m = 1, T0 = 1).

    Attributes
    ----------
    self_diffusion, self_diffusion_error : float
        D / sqrt(T_mean): the plateau of D(t) at T0, and the standard error of the block
        means (this N: module docstring, "Finite N").
    times, running : ndarray (L,)
        Lags and the running Green–Kubo integral D(t) (this N, not T-scaled).
    shear_viscosity, shear_viscosity_error, running_viscosity : float, float, ndarray
        eta = (n / (N T)) int <J(0) J(t)> dt of the kinetic stress J = sum_i v_i v_i
        (its traceless components averaged; V = N / n), over the same window, at T0
        (divided by sqrt(T_mean)), and its running integral: the whole eta at the
        Boltzmann level, the kinetic part of a gas's.
    thermal_conductivity, thermal_conductivity_error, running_thermal_conductivity
        kappa = (n / (N D T^2)) int <J^E(0) . J^E(t)> dt of the kinetic heat current
        J^E = sum_i v_i v_i^2 / 2 (the square well's potential 0 inside; module
        docstring, "Heat current"), over the same window, at T0 (divided by
        sqrt(T_mean)), and its running integral: the kinetic part of kappa.
    temperature : float
        T_mean = 2 <K> / (D (N - 1)), time-averaged.
    bridges_per_grain : float
        Time-averaged number of bridges per grain (2 nb / N).
    bridged_time_fraction : float
        Time-averaged fraction of grains that carry at least one bridge.
    bridged_origin_share, bridged_origin_fraction : float
        The share of D (over the plateau window) carried by time origins at which the
        grain was bridged, and the fraction of origins that were: a ratio above 1 means
        a grain that is bridged at t0 travels farther on than an average grain.
    reflections_per_capture, cores_per_capture, shielded_fraction : float
        Bound-cycle events per capture and the rejected (shadowed) contact candidates.
    collision_frequency : float
        Collisions (contacts + cores) per grain per unit time, 2 counts per collision.
    mismatch : float
        max |v_tracked - v_process| at the end of every generated stretch (0 up to
        round-off: the estimator saw every velocity change, kicks included).
    dim, n, density, eloss, rcrit, shielding, repeat_pairs, binding, thermostat,
    collisions, sample, lags, blocks, seed
        The run.
    """

    self_diffusion: float
    self_diffusion_error: float
    times: np.ndarray
    running: np.ndarray
    shear_viscosity: float
    shear_viscosity_error: float
    running_viscosity: np.ndarray
    thermal_conductivity: float
    thermal_conductivity_error: float
    running_thermal_conductivity: np.ndarray
    temperature: float
    bridges_per_grain: float
    bridged_time_fraction: float
    bridged_origin_share: float
    bridged_origin_fraction: float
    reflections_per_capture: float
    cores_per_capture: float
    shielded_fraction: float
    collision_frequency: float
    mismatch: float
    dim: int
    n: int
    density: float
    eloss: float
    rcrit: float
    shielding: bool
    repeat_pairs: bool
    binding: bool
    thermostat: bool
    collisions: int
    sample: float
    lags: int
    blocks: int
    seed: int

    def as_dict(self) -> dict:
        """The scalars (every attribute but the curves ``times`` and ``running*``)."""
        return {k: v for k, v in self.__dict__.items()
                if k not in ("times", "running", "running_viscosity",
                             "running_thermal_conductivity")}


@jit
def _currents(v, out):
    """The kinetic currents of the velocities v into out: first the independent traceless
    components of the stress J = sum_i v_i v_i (2-D: xy, (xx - yy)/2; 3-D: xy, xz, yz,
    (xx - yy)/2, (xx + yy - 2 zz)/(2 sqrt 3)), each with the variance of J_xy in an
    isotropic gas; then the D components of the heat current J^E = sum_i v_i e_i,
    e_i = v_i^2 / 2 (the square well's potential is 0 inside: module docstring)."""
    N, D = v.shape
    nc = 2 if D == 2 else 5
    for c in range(out.shape[0]):
        out[c] = 0.0
    for p in range(N):
        if D == 2:
            out[0] += v[p, 0] * v[p, 1]
            out[1] += 0.5 * (v[p, 0] * v[p, 0] - v[p, 1] * v[p, 1])
        else:
            out[0] += v[p, 0] * v[p, 1]
            out[1] += v[p, 0] * v[p, 2]
            out[2] += v[p, 1] * v[p, 2]
            out[3] += 0.5 * (v[p, 0] * v[p, 0] - v[p, 1] * v[p, 1])
            out[4] += ((v[p, 0] * v[p, 0] + v[p, 1] * v[p, 1] - 2.0 * v[p, 2] * v[p, 2])
                       / (2.0 * math.sqrt(3.0)))
        e = 0.0
        for d in range(D):
            e += 0.5 * v[p, d] * v[p, d]
        for d in range(D):
            out[nc + d] += v[p, d] * e


@jit
def _sample(ts, x, v, tl, deg, ring, vring, bring, ns, acc, cnt, accb, cntb, block, L,
            cur, cring, acce, acch, t_last):
    """Push the positions at time ts (streamed, not stored), the velocities and whether
    each grain is bridged into the ring; add v(t0) . (x(ts) - x(t0)) over grains for
    every lag whose origin exists (``accb``, ``cntb``: the grains bridged at t0 alone).
    The same for the currents (:func:`_currents`): ``cur`` = [J, G = int J dt up to
    t_last], ``cring`` holds (G, J) at the samples, ``acce`` gets J(t0) . (G(ts) - G(t0))
    of the stress components, ``acch`` that of the heat current."""
    N, D = x.shape
    r = ns % (L + 1)
    for p in range(N):
        for d in range(D):
            ring[r, p, d] = x[p, d] + v[p, d] * (ts - tl[p])
            vring[r, p, d] = v[p, d]
        bring[r, p] = deg[p] > 0
    nc = 2 if D == 2 else 5
    for c in range(cur.shape[1]):
        cring[r, 0, c] = cur[1, c] + cur[0, c] * (ts - t_last)
        cring[r, 1, c] = cur[0, c]
    for lag in range(1, min(ns, L) + 1):
        r0 = (ns - lag) % (L + 1)
        s = 0.0
        sb = 0.0
        nbr = 0
        for p in range(N):
            sp = 0.0
            for d in range(D):
                sp += vring[r0, p, d] * (ring[r, p, d] - ring[r0, p, d])
            s += sp
            if bring[r0, p]:
                sb += sp
                nbr += 1
        acc[block, lag - 1] += s
        cnt[block, lag - 1] += 1
        accb[block, lag - 1] += sb
        cntb[block, lag - 1] += nbr
        se = 0.0
        for c in range(nc):
            se += cring[r0, 1, c] * (cring[r, 0, c] - cring[r0, 0, c])
        acce[block, lag - 1] += se
        sh = 0.0
        for c in range(nc, nc + D):
            sh += cring[r0, 1, c] * (cring[r, 0, c] - cring[r0, 0, c])
        acch[block, lag - 1] += sh


@jit
def _track(kind, t, ii, jj, via, vja, ke, kf, kvm, x, v, tl, deg, clock, ring, vring,
           bring, st, acc, cnt, accb, cntb, block, dt, L, integ, cur, cring, acce, acch):
    """Walk one generated stretch: stream the two grains of every event to its time and
    set their logged velocities; after each kick set every velocity to kvm * f; sample
    every ``dt``.  ``deg`` counts each grain's bridges; ``clock`` = [time of the last
    event, next sample time]; ``st`` = [samples taken, bridges now, grains bridged now];
    ``integ`` = [int K dt, int nb dt, int (grains bridged) dt]; ``cur`` = [J, int J dt]
    (:func:`_currents`, J recomputed after every velocity change)."""
    N, D = x.shape
    q = 0
    nk = ke.shape[0]
    for e in range(kind.shape[0]):
        te = t[e]
        while clock[1] <= te:
            _sample(clock[1], x, v, tl, deg, ring, vring, bring, st[0], acc, cnt, accb, cntb,
                    block, L, cur, cring, acce, acch, clock[0])
            st[0] += 1
            clock[1] += dt
        kin = 0.0
        for p in range(N):
            for d in range(D):
                kin += 0.5 * v[p, d] * v[p, d]
        span = te - clock[0]
        integ[0] += kin * span
        integ[1] += st[1] * span
        integ[2] += st[2] * span
        for c in range(cur.shape[1]):
            cur[1, c] += cur[0, c] * span
        clock[0] = te
        i = ii[e]
        j = jj[e]
        for p in (i, j):
            for d in range(D):
                x[p, d] += v[p, d] * (te - tl[p])
            tl[p] = te
        for d in range(D):
            v[i, d] = via[e, d]
            v[j, d] = vja[e, d]
        k = kind[e]
        if k == TK.T_CAPTURE or k == TK.T_RUPTURE:
            step = 1 if k == TK.T_CAPTURE else -1
            st[1] += step
            for p in (i, j):
                if step < 0 and deg[p] == 1:
                    st[2] -= 1
                elif step > 0 and deg[p] == 0:
                    st[2] += 1
                deg[p] += step
        while q < nk and ke[q] == e:
            for p in range(N):
                for d in range(D):
                    x[p, d] += v[p, d] * (te - tl[p])
                    v[p, d] = kvm[q, p, d] * kf[q]
                tl[p] = te
            q += 1
        _currents(v, cur[0])


def kac_self_diffusion(dim: int, n: int, density: float, eloss: float, rcrit: float = 1.1,
                       *, collisions: int, transient: int | None = None,
                       shielding: bool = True, repeat_pairs: bool = False,
                       binding: bool = True, thermostat: bool = True,
                       kick_every: int | None = None, sample: float | None = None,
                       lags: int = 128, blocks: int = 10, seed: int = 0,
                       chunk: int = 20_000) -> KacDiffusionResult:
    """Self-diffusion coefficient (and the kinetic shear viscosity and thermal conductivity)
    of the wet Kac process (module docstring).

    Parameters
    ----------
    dim : {2, 3}
    n : int
        Grains (>= 2).
    density : float
        n sigma^D.
    eloss : float
        E_loss / T0 >= 0 (0: dry hard disks / spheres).
    rcrit : float
        r_crit / sigma > 1.
    collisions : int
        Measured collisions, contacts + cores (>= blocks).
    transient : int, optional
        Collisions before measuring (default 20 N).
    shielding, repeat_pairs, binding : bool
        The process' switches (:func:`wetgas.analysis.kac_wet.kac_wet_lyapunov`); the
        defaults are the kinetic model that reproduces the measured KS entropy
        (docs/assumptions.md, "Shielding").
    thermostat : bool
        The rescaling thermostat (needed for E_loss > 0 to keep T).
    kick_every : int, optional
        Collisions between kicks (default N // 4).
    sample : float, optional
        Time between samples (default a quarter of the dry mean free time at T0).
    lags : int
        Lags of D(t) (>= 4); t_max = lags * sample, the plateau is [t_max / 2, t_max].
    blocks : int
        Runs of collisions for the error bars (>= 2).
    seed : int
    chunk : int
        Collisions generated per stretch (bounds the memory of the event log).

    Returns
    -------
    KacDiffusionResult
    """
    check_parameters(dim, n, density, eloss, rcrit)
    check_range("collisions", collisions, 1)
    check_range("lags", lags, 4)
    check_range("blocks", blocks, 2)
    check_range("chunk", chunk, 1)
    if collisions < blocks:
        raise ParameterError("collisions", collisions, f">= blocks ({blocks})")
    D, N = int(dim), int(n)
    transient = 20 * N if transient is None else int(transient)
    check_range("transient", transient, 0)
    if sample is None:
        sample = 0.25 / _dry_frequency(D, density)
    check_range("sample", sample, 0.0, lo_open=True)
    proc = WetKacProcess(D, N, density, eloss, rcrit, thermostat=thermostat,
                         kick_every=kick_every, seed=seed, binding=binding,
                         repeat_pairs=repeat_pairs, shielding=shielding)
    st = proc.state
    done = 0
    while done < transient:
        done += proc.generate(min(chunk, transient - done)).collisions
    L = int(lags)
    x = np.zeros((N, D))
    v = st.vel.copy()
    t_start = float(st.now[0])
    tl = np.full(N, t_start)
    clock = np.array([t_start, t_start])
    ring = np.zeros((L + 1, N, D))
    vring = np.zeros((L + 1, N, D))
    deg = st.deg.copy()
    state = np.array([0, int(st.nb[0]), int(np.count_nonzero(deg))], dtype=np.int64)
    integ = np.zeros(3)
    bring = np.zeros((L + 1, N), dtype=np.bool_)
    nc = 2 if D == 2 else 5
    cur = np.zeros((2, nc + D))
    _currents(v, cur[0])
    cring = np.zeros((L + 1, 2, nc + D))
    acce = np.zeros((blocks, L))
    acch = np.zeros((blocks, L))
    acc = np.zeros((blocks, L))
    cnt = np.zeros((blocks, L), dtype=np.int64)
    accb = np.zeros((blocks, L))
    cntb = np.zeros((blocks, L), dtype=np.int64)
    edges = np.linspace(0, collisions, blocks + 1).astype(np.int64)
    tot = np.zeros_like(st.count)
    mismatch = 0.0
    done = 0
    while done < collisions:
        b = int(np.searchsorted(edges, done, side="right")) - 1
        stretch = proc.generate(min(chunk, int(edges[b + 1]) - done))
        kind, t, ii, jj, _, _, _, via, vja, _ = stretch.log
        ke, kf, kvm = stretch.kicks
        _track(kind, t, ii, jj, via, vja, ke, kf, kvm, x, v, tl, deg, clock, ring, vring,
               bring, state, acc, cnt, accb, cntb, b, float(sample), L, integ, cur, cring,
               acce, acch)
        mismatch = max(mismatch, float(np.max(np.abs(v - st.vel))),
                       float(np.max(np.abs(deg - st.deg))))
        tot += stretch.counts
        done += stretch.collisions
    span = clock[0] - t_start
    T_mean = 2.0 * integ[0] / span / (D * (N - 1))
    per = acc / np.maximum(cnt, 1) / (N * D)   # D(t) per block, this N, T not scaled
    w0 = L // 2
    plateau = per[:, w0 - 1:].mean(axis=1)
    run = acc.sum(axis=0) / np.maximum(cnt.sum(axis=0), 1) / (N * D)
    scale = 1.0 / math.sqrt(T_mean)
    # eta = (n / (N T)) int <J(0) J(t)> dt per component (V = N / n), at T0
    pref = density / (N * T_mean * nc) / math.sqrt(T_mean)
    eta_run = acce.sum(axis=0) / np.maximum(cnt.sum(axis=0), 1) * pref
    eta_blocks = (acce / np.maximum(cnt, 1) * pref)[:, w0 - 1:].mean(axis=1)
    # kappa = (n / (N D T^2)) int <J^E(0) . J^E(t)> dt (the D components averaged), at T0
    pref_h = density / (N * T_mean**2 * D) / math.sqrt(T_mean)
    kap_run = acch.sum(axis=0) / np.maximum(cnt.sum(axis=0), 1) * pref_h
    kap_blocks = (acch / np.maximum(cnt, 1) * pref_h)[:, w0 - 1:].mean(axis=1)
    win = slice(w0 - 1, None)
    share = float(accb[:, win].sum() / acc[:, win].sum())
    origins = float(cntb[:, win].sum() / (N * cnt[:, win].sum()))
    ncap = max(int(tot[C_CAPTURE]), 1)
    coll = int(tot[C_CAPTURE] + tot[C_CONTACT_DRY] + tot[C_CORE])
    return KacDiffusionResult(
        self_diffusion=float(run[w0 - 1:].mean()) * scale,
        self_diffusion_error=float(plateau.std(ddof=1) / math.sqrt(blocks)) * scale,
        times=sample * np.arange(1, L + 1), running=run,
        shear_viscosity=float(eta_run[w0 - 1:].mean()),
        shear_viscosity_error=float(eta_blocks.std(ddof=1) / math.sqrt(blocks)),
        running_viscosity=eta_run,
        thermal_conductivity=float(kap_run[w0 - 1:].mean()),
        thermal_conductivity_error=float(kap_blocks.std(ddof=1) / math.sqrt(blocks)),
        running_thermal_conductivity=kap_run,
        temperature=float(T_mean), bridges_per_grain=float(2.0 * integ[1] / span / N),
        bridged_time_fraction=float(integ[2] / span / N),
        bridged_origin_share=share, bridged_origin_fraction=origins,
        reflections_per_capture=float(tot[C_REFLECT]) / ncap,
        cores_per_capture=float(tot[C_CORE]) / ncap,
        shielded_fraction=float(tot[C_SHIELDED]) / max(coll + int(tot[C_SHIELDED]), 1),
        collision_frequency=2.0 * coll / span / N, mismatch=mismatch, dim=D, n=N,
        density=float(density), eloss=float(eloss), rcrit=float(rcrit),
        shielding=bool(shielding), repeat_pairs=bool(repeat_pairs), binding=bool(binding),
        thermostat=bool(thermostat), collisions=int(collisions), sample=float(sample),
        lags=L, blocks=int(blocks), seed=int(seed))


def _dry_frequency(D: int, density: float) -> float:
    """Boltzmann collision frequency n S_D <|g|> of hard grains at T = 1 (sigma = m = 1):
    S_D the cross-section (pi in 3-D, 2 in 2-D), <|g|> = sqrt(2) <|v|> the mean relative
    speed (4 / sqrt(pi) in 3-D, sqrt(pi) in 2-D)."""
    S = math.pi ** ((D - 1) / 2) / math.gamma((D + 1) / 2)
    g = 2.0 * math.gamma((D + 1) / 2) / math.gamma(D / 2)  # <|g|>, variance 2 per axis
    return density * S * g
