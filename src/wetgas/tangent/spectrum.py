"""Tangent-space dynamics on the event-driven engine: Lyapunov spectra and the KS entropy.

The engine (:class:`wetgas.sim.engine.Simulation`, ``log_events=True``) logs every
physical event with its time, pair, contact normal and both velocities before and after.
That is all a linearised event map needs: this module *replays* the log, rebuilding the
positions from the state at the start of a segment plus the logged velocities and event
times (no re-simulation, so the replay cannot drift chaotically; its residuals are
checked at every event), and carries k tangent vectors through free flights and the
linearised pair maps of :mod:`wetgas.tangent._kernels`.

Phase-space ordering of a tangent vector (units sigma = m = 1): ``(dq, dp)`` with
``dq = dq.reshape(N * D)`` in particle-id order, then ``dp`` likewise, 2 D N entries.

Lyapunov exponents follow Benettin et al. / Shimada-Nagashima: every ``reortho_every``
collisions the k vectors are QR-decomposed (Gram-Schmidt), the logarithms of |R_ii|
accumulated and the vectors replaced by Q.  Exponents are in units of inverse time
(sigma / sqrt(T_unit / m)); error bars are standard errors of block averages.

Thermostat ``'rescale'`` (optional): at every re-orthonormalisation the (round-off) mean
velocity is removed and the velocities are multiplied by f = sqrt(K0 / K) (K the kinetic
energy, K0 the initial one), and the
tangent vectors by the exact linearisation of that kick,
dp' = f (dp - p (p . dp) / (2 K)).  This map is singular: it annihilates the
kinetic-energy direction (p . dp' = 0), so one exponent is -inf (reported as such);
it also breaks the pairing of the spectrum.  The positive exponents are those of the
kicked (thermostatted) dynamics.

Thermostat ``'andersen'``: at every re-orthonormalisation a fraction of the particles
(drawn with a generator seeded from ``seed``) get fresh Maxwell velocities at the start
temperature, the mean velocity is removed and the kinetic energy rescaled to K0, as the
engine's Andersen-like thermostat does.  Given the draws this is a deterministic map,
and its exact linearisation (:func:`andersen_map`) zeroes the velocity perturbations of
the re-drawn particles (their new velocities do not depend on the state), removes the
mean of the others and applies the rescaling kick's map.  It annihilates D m directions
per kick (m re-drawn particles), so the lower spectrum goes to -inf; the positive
exponents are those of the randomly kicked dynamics for that noise realisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wetgas.errors import ParameterError, check_range
from wetgas.sim.engine import EVENT_KINDS, Simulation, check_collapse
from wetgas.sim.state import SimState
from wetgas.tangent import _kernels as TK

#: Kernel code of each logged event kind (the engine's LOG_* codes).
KIND_CODES = {name: code for code, name in EVENT_KINDS.items()}


def _radii(log: dict, R: np.ndarray) -> np.ndarray:
    """Nominal separation (sigma) of every logged event, from its kind and new region."""
    kind, step = log["kind"], np.asarray(log["step"], dtype=np.int64)
    out = np.ones(len(kind))
    K = len(R) - 1
    for name, sel_r in (("step_in", lambda s: R[s + 1]), ("step_out", lambda s: R[s]),
                        ("reflection", lambda s: R[s + 1])):
        sel = kind == name
        if np.any(sel):
            out[sel] = sel_r(step[sel])
    out[kind == "rupture"] = R[K]
    return out


def _log_arrays(log: dict, R: np.ndarray, t0: float):
    kind = np.array([KIND_CODES[k] for k in log["kind"]], dtype=np.int64)
    return (kind, np.asarray(log["time"], dtype=float) - t0,
            np.asarray(log["i"], dtype=np.int64), np.asarray(log["j"], dtype=np.int64),
            np.ascontiguousarray(log["normal"], dtype=float),
            np.ascontiguousarray(log["vi_before"], dtype=float),
            np.ascontiguousarray(log["vj_before"], dtype=float),
            np.ascontiguousarray(log["vi_after"], dtype=float),
            np.ascontiguousarray(log["vj_after"], dtype=float),
            _radii(log, R))


def _check_vectors(vectors, N, D) -> np.ndarray:
    Y = np.asarray(vectors, dtype=float)
    if Y.ndim == 1:
        Y = Y[None, :]
    if Y.ndim != 2 or Y.shape[1] != 2 * D * N:
        raise ParameterError("vectors", Y.shape, f"shape (k, 2 D N) = (k, {2 * D * N})")
    if not np.all(np.isfinite(Y)):
        raise ParameterError("vectors", "array with NaN/inf", "finite values")
    return Y


def _split(Y, N, D):
    k = Y.shape[0]
    dq = np.ascontiguousarray(Y[:, :N * D].reshape(k, N, D))
    dv = np.ascontiguousarray(Y[:, N * D:].reshape(k, N, D))
    return dq, dv


def _join(dq, dv):
    k = dq.shape[0]
    return np.concatenate([dq.reshape(k, -1), dv.reshape(k, -1)], axis=1)


@dataclass
class Replay:
    """Result of :func:`propagate_tangent`.

    Attributes
    ----------
    vectors : ndarray, shape (k, 2 D N)
        Tangent vectors at the end time.
    pos, vel : ndarray, shape (N, D)
        Replayed positions (unwrapped from the start state) and velocities at the end.
    max_velocity_mismatch : float
        Largest |v_replay - v_logged before the event| over all events (velocity units).
    max_normal_mismatch : float
        Largest component difference between the replayed and the logged unit normal.
    max_radius_mismatch : float
        Largest | |r_ij| - nominal event radius | (sigma).
    events : int
        Number of events replayed.
    """

    vectors: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    max_velocity_mismatch: float
    max_normal_mismatch: float
    max_radius_mismatch: float
    events: int


def propagate_tangent(state: SimState, log: dict, vectors, t_end: float,
                      radii: np.ndarray | None = None) -> Replay:
    """Carry tangent vectors along a logged run from ``state`` to absolute time ``t_end``.

    Parameters
    ----------
    state : SimState
        The state the logged run started from (positions, velocities at ``state.time``).
    log : dict
        :meth:`Simulation.event_log` of that run (all its events up to ``t_end``).
    vectors : array_like, shape (k, 2 D N) or (2 D N,)
        Tangent vectors (dq, dp) at ``state.time`` (module docstring for the order).
    t_end : float
        Absolute end time, >= ``state.time`` and >= the last logged event.
    radii : ndarray, optional
        The engine's staircase radii ``Simulation.R`` (R[0] = 1, R[K] = r_crit); needed
        for wet runs (default: dry, every event at sigma).

    Returns
    -------
    Replay
    """
    if not isinstance(state, SimState):
        raise ParameterError("state", type(state).__name__, "a SimState")
    N, D = state.n, state.dim
    Y = _check_vectors(vectors, N, D)
    t0 = float(state.time)
    times = np.asarray(log["time"], dtype=float)
    last = float(times[-1]) if times.size else t0
    check_range("t_end", t_end, max(t0, last))
    R = np.array([1.0, 1.0]) if radii is None else np.asarray(radii, dtype=float)
    arrs = _log_arrays(log, R, t0)
    x = state.pos.astype(float).copy()
    v = state.vel.astype(float).copy()
    tl = np.zeros(N)
    dq, dv = _split(Y, N, D)
    diag = np.zeros(3)
    TK.replay(*arrs, x, v, tl, state.box.astype(float), dq, dv, diag)
    TK.sync_all(float(t_end) - t0, x, v, tl, dq, dv)
    return Replay(_join(dq, dv), x, v, float(diag[0]), float(diag[1]), float(diag[2]),
                  int(times.size))


def kick_map(vel: np.ndarray, vectors: np.ndarray, factor: float) -> np.ndarray:
    """Linearisation of the rescaling kick v -> f(v) v, f = sqrt(K0 / K(v)).

    dp' = f (dp - p (p . dp) / (2 K)), dq' = dq; K = sum p^2 / 2 before the kick.

    Parameters
    ----------
    vel : ndarray, shape (N, D)
        Velocities before the kick.
    vectors : ndarray, shape (k, 2 D N)
        Tangent vectors before the kick.
    factor : float
        The kick's f.

    Returns
    -------
    ndarray, shape (k, 2 D N)
    """
    p = np.asarray(vel, dtype=float).reshape(-1)
    Y = np.array(vectors, dtype=float)
    m = p.size
    K = 0.5 * float(p @ p)
    dp = Y[:, m:]
    Y[:, m:] = factor * (dp - np.outer(dp @ p, p) / (2.0 * K))
    return Y


def rescale_kick(vel: np.ndarray, K0: float):
    """The rescaling kick: the mean velocity removed, the kinetic energy rescaled to K0.

    Returns the new velocities, the factor f and the mean-free velocities before the
    rescaling (what :func:`kick_map` linearises around).  In the rescaling thermostat
    the mean is round-off (momentum is conserved), but every kick of a dissipating gas
    multiplies it by f > 1 until the centre of mass holds the kinetic energy.
    """
    v = np.array(vel, dtype=float)
    v -= v.mean(axis=0)
    f = math.sqrt(K0 / (0.5 * float(np.sum(v * v))))
    return v * f, f, v


def andersen_kick(vel: np.ndarray, pick: np.ndarray, fresh: np.ndarray, K0: float):
    """The Andersen-like kick: rows ``pick`` of the (N, D) velocities replaced by
    ``fresh``, then :func:`rescale_kick`.

    Returns the new velocities, the rescaling factor f and the velocities just before
    the rescaling (what :func:`andersen_map` linearises around).
    """
    v = np.array(vel, dtype=float)
    v[pick] = fresh
    return rescale_kick(v, K0)


def andersen_map(vel_mid: np.ndarray, pick: np.ndarray, vectors: np.ndarray,
                 factor: float) -> np.ndarray:
    """Linearisation of :func:`andersen_kick` for tangent vectors (k, 2 D N).

    dp of the re-drawn particles -> 0, then minus the mean over particles, then the
    rescaling kick's map (:func:`kick_map`) around ``vel_mid``, the mean-free velocities
    before the rescaling; dq unchanged.
    """
    vm = np.asarray(vel_mid, dtype=float)
    N, D = vm.shape
    Y = np.array(vectors, dtype=float)
    dp = Y[:, N * D:].reshape(len(Y), N, D)
    dp[:, pick] = 0.0
    dp -= dp.mean(axis=1, keepdims=True)
    Y[:, N * D:] = dp.reshape(len(Y), N * D)
    return kick_map(vm, Y, factor)


@dataclass
class LyapunovResult:
    """Lyapunov spectrum and KS entropy of a run (:func:`lyapunov_spectrum`).

    Attributes
    ----------
    exponents : ndarray, shape (k,)
        lambda_1 >= ... >= lambda_k, inverse time units.
    errors : ndarray, shape (k,)
        Standard errors from block averages.
    block_exponents : ndarray, shape (blocks, k)
    ks_entropy, ks_error : float
        h_KS = sum of the positive exponents (only meaningful for k = 2 D N or k large
        enough to contain every positive exponent) and its block error.
    collision_frequency : float
        nu = 2 (core collisions) / (N time), per particle.
    h_per_collision, h_per_collision_error : float
        h_KS / (N nu) with its block error (ratio of block sums per block).
    encounter_frequency : float
        nu_enc = 2 (new binary encounters) / (N time): dry, every core collision; wet,
        the captures only (the cores of a bridged pair belong to one bound orbit, which
        the dilute theory counts as one collision).
    h_per_encounter, h_per_encounter_error : float
        h_KS / (N nu_enc) and its block error: the normalisation of the dilute theory
        (inf where no, or some block has no, encounter).
    time : float
        Measured time (after the transient).
    collisions : int
        Core collisions measured (captures included), as the engine counts them.
    events : int
        Physical events measured.
    temperature : tuple of float
        T at the start and end of the measurement.
    replay_mismatch : tuple of float
        Largest velocity, normal and radius mismatch of the replay (should be round-off).
    n, dim, density : int, int, float
        N, D and n sigma^D.
    counts : dict
        Event counts by kind over the measurement.
    """

    exponents: np.ndarray
    errors: np.ndarray
    block_exponents: np.ndarray
    ks_entropy: float
    ks_error: float
    collision_frequency: float
    h_per_collision: float
    h_per_collision_error: float
    encounter_frequency: float
    h_per_encounter: float
    h_per_encounter_error: float
    time: float
    collisions: int
    events: int
    temperature: tuple
    replay_mismatch: tuple
    n: int
    dim: int
    density: float
    counts: dict = field(default_factory=dict)

    def pair_sums(self) -> np.ndarray:
        """lambda_i + lambda_{k+1-i} for i = 1..k/2 (conjugate pairing: all ~0 if symplectic)."""
        lam = self.exponents
        h = lam.size // 2
        return lam[:h] + lam[::-1][:h]


def ks_entropy(exponents) -> float:
    """Kolmogorov-Sinai entropy from a spectrum (Pesin): the sum of the positive exponents.

    Parameters
    ----------
    exponents : array_like
        Lyapunov exponents (inverse time).

    Returns
    -------
    float
        h_KS in inverse time units (nats per time).
    """
    lam = np.asarray(exponents, dtype=float)
    if lam.ndim != 1 or np.any(np.isnan(lam)):
        raise ParameterError("exponents", lam.shape, "a 1-D array without NaN")
    return float(np.sum(lam[lam > 0]))


def _check_int(name, value, lo):
    if isinstance(value, bool) or int(value) != value or value < lo:
        raise ParameterError(name, value, f"an integer >= {lo}")
    return int(value)


def lyapunov_spectrum(state: SimState, model="dry", eloss: float = 0.0, rcrit: float = 1.0,
                      collisions: int = 10000, k: int | None = None,
                      reortho_every: int | None = None, steps: int = 1,
                      restitution: float = 1.0, blocks: int = 10, transient: int = 0,
                      thermostat=False, seed: int = 0,
                      andersen_fraction: float = 0.1,
                      elastic_speed: float = 0.0) -> LyapunovResult:
    """Lyapunov spectrum by Benettin / QR re-orthonormalisation along an EDMD run.

    Parameters
    ----------
    state : SimState
        Start state (N particles in D dimensions, periodic box).
    model : {'dry', 'minimal', 'squarewell', 'extended'} or BridgeModel
        Interaction, as in :class:`~wetgas.sim.engine.Simulation`.
    eloss : float
        Bridge energy E_loss >= 0 (energy units of the state's T).
    rcrit : float
        Rupture distance in sigma (wet models).
    collisions : int
        Core collisions of the measurement, >= blocks (after the transient).
    k : int, optional
        Number of tangent vectors, 1 <= k <= 2 D N (default 2 D N, the full spectrum).
    reortho_every : int, optional
        Collisions between re-orthonormalisations, >= 1 (default max(1, N // 4)).
    steps : int
        Staircase steps of a continuous bridge law.
    restitution : float
        Core restitution 0 < e <= 1.
    blocks : int
        Number of blocks for the error bars, >= 2.
    transient : int
        Collisions run (with the tangent vectors) before measuring, to let the vectors
        align with the Lyapunov directions, >= 0.
    thermostat : {False, 'rescale', 'andersen'}
        At every re-orthonormalisation: rescale the kinetic energy to its start value,
        or re-draw a fraction of the velocities first (Andersen-like); both with their
        exact linearisation (see the module docstring).
    seed : int
        Seed of the random initial tangent vectors and of the Andersen draws.
    andersen_fraction : float
        Fraction of particles re-drawn per kick (``'andersen'``), 0 < f <= 1.
    elastic_speed : float
        Core impacts slower than this are elastic (see
        :class:`~wetgas.sim.engine.Simulation`); the maps read each collision's
        restitution off the logged velocities.

    Returns
    -------
    LyapunovResult
    """
    if not isinstance(state, SimState):
        raise ParameterError("state", type(state).__name__, "a SimState")
    N, D = state.n, state.dim
    m = 2 * D * N
    k = m if k is None else _check_int("k", k, 1)
    if k > m:
        raise ParameterError("k", k, f"1 <= k <= 2 D N = {m}")
    blocks = _check_int("blocks", blocks, 2)
    collisions = _check_int("collisions", collisions, blocks)
    transient = _check_int("transient", transient, 0)
    every = max(1, N // 4) if reortho_every is None else _check_int("reortho_every",
                                                                     reortho_every, 1)
    if thermostat not in (False, None, "rescale", "andersen"):
        raise ParameterError("thermostat", thermostat, "False, 'rescale' or 'andersen'")
    check_range("andersen_fraction", andersen_fraction, 0.0, 1.0, lo_open=True)
    kw = {"model": model, "eloss": eloss, "rcrit": rcrit, "steps": steps,
          "restitution": restitution, "elastic_speed": elastic_speed, "log_events": True}
    sim = Simulation(state, **kw)
    R = sim.R if sim.wet else np.array([1.0, 1.0])
    rng = np.random.default_rng(seed)
    Y, _ = np.linalg.qr(rng.normal(size=(m, k)))
    Y = np.ascontiguousarray(Y.T)
    K0 = state.kinetic_energy()
    T0 = state.temperature()
    rng_kick = np.random.default_rng([seed, 1])  # the Andersen draws (own stream)
    n_draw = max(1, int(round(andersen_fraction * N)))
    nseg_meas = max(blocks, int(math.ceil(collisions / every)))
    nseg_tr = int(math.ceil(transient / every)) if transient else 0
    seg_block = np.array_split(np.arange(nseg_meas), blocks)
    block_of = np.empty(nseg_meas, dtype=np.int64)
    for b, segs in enumerate(seg_block):
        block_of[segs] = b
    blog = np.zeros((blocks, k))
    btime = np.zeros(blocks)
    bcoll = np.zeros(blocks)
    benc = np.zeros(blocks)
    diag = np.zeros(3)
    counts = {name: 0 for name in KIND_CODES}
    nev = 0
    cur = sim.state()
    T_start = None
    stretch_t, stretch_c = 0.0, 0  # for the collapse test (the engine is rebuilt at kicks)
    for seg in range(nseg_tr + nseg_meas):
        measuring = seg >= nseg_tr
        if measuring and T_start is None:
            T_start = cur.temperature()
        t0 = sim.time
        sim.run(collisions=every)
        log = sim.event_log()
        stretch_t += sim.time - t0
        stretch_c += int(np.sum(np.isin(log["kind"], ("core", "capture"))))
        if stretch_c >= N:
            check_collapse(D, N, N / state.volume, sim.temperature(), stretch_t, stretch_c,
                           restitution, sim.time)
            stretch_t, stretch_c = 0.0, 0
        arrs = _log_arrays(log, R, t0)
        x = cur.pos.copy()
        v = cur.vel.copy()
        tl = np.zeros(N)
        dq, dv = _split(Y, N, D)
        TK.replay(*arrs, x, v, tl, cur.box, dq, dv, diag)
        TK.sync_all(sim.time - t0, x, v, tl, dq, dv)
        Y = _join(dq, dv)
        cur = sim.state()
        if thermostat:
            if thermostat == "rescale":
                vel, f, vmid = rescale_kick(cur.vel, K0)
                Y = kick_map(vmid, Y, f)  # the exact map of the momentum-free trajectory
            else:
                pick = np.sort(rng_kick.choice(N, size=n_draw, replace=False))
                fresh = rng_kick.normal(0.0, math.sqrt(T0), size=(n_draw, D))
                vel, f, vmid = andersen_kick(cur.vel, pick, fresh, K0)
                Y = andersen_map(vmid, pick, Y, f)
            cur = SimState(dim=D, box=cur.box, pos=cur.pos, vel=vel, time=cur.time,
                           bonds=cur.bonds, bond_step=cur.bond_step,
                           dissipated=cur.dissipated, counters=cur.counters,
                           params=cur.params, rng_state=cur.rng_state,
                           bond_pending=cur.bond_pending)
            sim = Simulation(cur, **kw)
        Qm, Rm = np.linalg.qr(Y.T)
        Y = np.ascontiguousarray(Qm.T)
        if measuring:
            b = block_of[seg - nseg_tr]
            with np.errstate(divide="ignore"):
                blog[b] += np.log(np.abs(np.diag(Rm)))
            btime[b] += sim.time - t0
            nk = {name: int(np.sum(log["kind"] == name)) for name in KIND_CODES}
            bcoll[b] += nk["core"] + nk["capture"]
            benc[b] += nk["capture"] if sim.wet else nk["core"]
            nev += len(log["kind"])
            for name in KIND_CODES:
                counts[name] += nk[name]
    T_end = cur.temperature()
    ttot = float(btime.sum())
    with np.errstate(invalid="ignore"):
        lam = blog.sum(axis=0) / ttot
        blam = blog / btime[:, None]
    order = np.argsort(-lam, kind="stable")
    lam, blam = lam[order], blam[:, order]
    with np.errstate(invalid="ignore"):
        err = blam.std(axis=0, ddof=1) / math.sqrt(blocks)
    pos = lam > 0
    h = float(np.sum(lam[pos]))
    bh = blam[:, pos].sum(axis=1)
    herr = float(bh.std(ddof=1) / math.sqrt(blocks))
    coll = int(bcoll.sum())
    nu = 2.0 * coll / (N * ttot)
    bnu = 2.0 * bcoll / (N * btime)
    bhn = bh / (N * bnu)
    nue = 2.0 * float(benc.sum()) / (N * ttot)
    if np.all(benc > 0):
        bhe = bh / (N * 2.0 * benc / (N * btime))
        hee = float(bhe.std(ddof=1) / math.sqrt(blocks))
    else:  # a block without any encounter (a gas frozen into clusters)
        hee = math.inf
    return LyapunovResult(
        exponents=lam, errors=err, block_exponents=blam, ks_entropy=h, ks_error=herr,
        collision_frequency=nu, h_per_collision=h / (N * nu),
        h_per_collision_error=float(bhn.std(ddof=1) / math.sqrt(blocks)),
        encounter_frequency=nue, h_per_encounter=h / (N * nue) if nue > 0 else math.inf,
        h_per_encounter_error=hee, time=ttot,
        collisions=coll, events=nev, temperature=(float(T_start), float(T_end)),
        replay_mismatch=tuple(float(d) for d in diag), n=N, dim=D,
        density=N / state.volume, counts=counts)
