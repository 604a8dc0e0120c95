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

import json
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


#: Version of :meth:`LyapunovRun.state_dict` (checked on resume).
STATE_VERSION = 1

_CONFIG_KEYS = ("model", "eloss", "rcrit", "collisions", "k", "reortho_every", "steps",
                "restitution", "blocks", "transient", "thermostat", "seed",
                "andersen_fraction", "elastic_speed")


def _config_json(cfg: dict) -> str:
    """The run's arguments as JSON (a BridgeModel by its repr): what a resume must match."""
    def conv(v):
        return v if v is None or isinstance(v, (bool, int, float, str)) else repr(v)
    return json.dumps({key: conv(cfg[key]) for key in _CONFIG_KEYS}, sort_keys=True)


class LyapunovRun:
    """A resumable Lyapunov-spectrum run (Benettin / QR along an EDMD run).

    :func:`lyapunov_spectrum` is ``LyapunovRun(...).run().result()``.  The run proceeds
    in re-orthonormalisation *segments* of ``reortho_every`` core collisions; between
    segments it can be stopped, exported with :meth:`state_dict` and continued with
    :meth:`from_state_dict`, bitwise identically to an uninterrupted run.

    Parameters
    ----------
    state, model, eloss, rcrit, collisions, k, reortho_every, steps, restitution, blocks,
    transient, thermostat, seed, andersen_fraction, elastic_speed
        As for :func:`lyapunov_spectrum`.

    Attributes
    ----------
    collisions_total : int
        Core collisions of the whole run, transient and measurement (whole segments).
    collisions_done : int
        Core collisions run so far.
    finished : bool
        True once every segment has run (:meth:`result` is then available).
    state : SimState
        Engine state at the current segment boundary (after a thermostat kick).
    vectors : ndarray, shape (k, 2 D N)
        Current orthonormal tangent vectors, ``(dq, dp)`` order (read-only view).
    last_log : dict or None
        The engine's event log (:meth:`Simulation.event_log`) of the last segment.
    last_log_r : ndarray, shape (k,), or None
        ln |R_ii| of the last QR decomposition, in column order.
    """

    def __init__(self, state: SimState, model="dry", eloss: float = 0.0,
                 rcrit: float = 1.0, collisions: int = 10000, k: int | None = None,
                 reortho_every: int | None = None, steps: int = 1,
                 restitution: float = 1.0, blocks: int = 10, transient: int = 0,
                 thermostat=False, seed: int = 0, andersen_fraction: float = 0.1,
                 elastic_speed: float = 0.0):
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
        self._config = {"model": model, "eloss": eloss, "rcrit": rcrit,
                        "collisions": collisions, "k": k, "reortho_every": reortho_every,
                        "steps": steps, "restitution": restitution, "blocks": blocks,
                        "transient": transient, "thermostat": thermostat or False,
                        "seed": seed, "andersen_fraction": andersen_fraction,
                        "elastic_speed": elastic_speed}
        self._kw = {"model": model, "eloss": eloss, "rcrit": rcrit, "steps": steps,
                    "restitution": restitution, "elastic_speed": elastic_speed,
                    "log_events": True}
        self.n, self.dim, self.k, self.every = N, D, k, every
        self.blocks, self.thermostat = blocks, thermostat or False
        self.restitution = float(restitution)
        self.volume = state.volume
        self.K0 = state.kinetic_energy()
        self.T0 = state.temperature()
        # the engine records T0 (it runs no thermostat of its own), so the states
        # exported at boundaries do not depend on where the engine was rebuilt
        self._kw["temperature"] = self.T0
        self._sim = Simulation(state, **self._kw)
        self._R = self._sim.R if self._sim.wet else np.array([1.0, 1.0])
        rng = np.random.default_rng(seed)
        Y, _ = np.linalg.qr(rng.normal(size=(m, k)))
        self._Y = np.ascontiguousarray(Y.T)
        self._rng_kick = np.random.default_rng([seed, 1])  # the Andersen draws (own stream)
        self._n_draw = max(1, int(round(andersen_fraction * N)))
        self._nseg_meas = max(blocks, int(math.ceil(collisions / every)))
        self._nseg_tr = int(math.ceil(transient / every)) if transient else 0
        self._block_of = np.empty(self._nseg_meas, dtype=np.int64)
        for b, segs in enumerate(np.array_split(np.arange(self._nseg_meas), blocks)):
            self._block_of[segs] = b
        self._blog = np.zeros((blocks, k))
        self._btime = np.zeros(blocks)
        self._bcoll = np.zeros(blocks)
        self._benc = np.zeros(blocks)
        self._diag = np.zeros(3)
        self._counts = {name: 0 for name in KIND_CODES}
        self._nev = 0
        self._seg = 0
        self._done = 0
        self._T_start = math.nan
        # the collapse test's stretch (the engine is rebuilt at kicks and on resume)
        self._stretch_t, self._stretch_c = 0.0, 0
        self._cur = self._sim.state()
        self.last_log = None
        self.last_log_r = None

    # -- progress ----------------------------------------------------------------------
    @property
    def collisions_total(self) -> int:
        """Core collisions of the whole run (transient + measurement, whole segments)."""
        return (self._nseg_tr + self._nseg_meas) * self.every

    @property
    def collisions_done(self) -> int:
        """Core collisions run so far."""
        return self._done

    @property
    def finished(self) -> bool:
        """True once every segment has run."""
        return self._seg >= self._nseg_tr + self._nseg_meas

    @property
    def state(self) -> SimState:
        """Engine state at the current segment boundary."""
        return self._cur

    @property
    def vectors(self) -> np.ndarray:
        """Orthonormal tangent vectors (k, 2 D N) at the current boundary (read-only)."""
        view = self._Y.view()
        view.flags.writeable = False
        return view

    def run(self) -> LyapunovRun:
        """Run to the end; returns self (``LyapunovRun(...).run().result()``)."""
        self.advance()
        return self

    def advance(self, collisions: int | None = None) -> bool:
        """Run whole segments until at least ``collisions`` more core collisions are done.

        Parameters
        ----------
        collisions : int, optional
            Core collisions to run at least (the last segment is completed, so that the
            run stops at a boundary a checkpoint can resume from bitwise); None: to the end.

        Returns
        -------
        bool
            :attr:`finished`.
        """
        if collisions is not None:
            collisions = _check_int("collisions", collisions, 0)
        target = math.inf if collisions is None else self._done + collisions
        while not self.finished and self._done < target:
            self._segment()
        return self.finished

    def _segment(self):
        """One re-orthonormalisation segment (the body of the Benettin loop)."""
        N, D = self.n, self.dim
        sim, cur = self._sim, self._cur
        measuring = self._seg >= self._nseg_tr
        if measuring and math.isnan(self._T_start):
            self._T_start = cur.temperature()
        t0 = sim.time
        sim.run(collisions=self.every)
        log = sim.event_log()
        ncoll = int(np.sum(np.isin(log["kind"], ("core", "capture"))))
        self._stretch_t += sim.time - t0
        self._stretch_c += ncoll
        if self._stretch_c >= N:
            check_collapse(D, N, N / self.volume, sim.temperature(), self._stretch_t,
                           self._stretch_c, self.restitution, sim.time)
            self._stretch_t, self._stretch_c = 0.0, 0
        arrs = _log_arrays(log, self._R, t0)
        x = cur.pos.copy()
        v = cur.vel.copy()
        tl = np.zeros(N)
        dq, dv = _split(self._Y, N, D)
        TK.replay(*arrs, x, v, tl, cur.box, dq, dv, self._diag)
        TK.sync_all(sim.time - t0, x, v, tl, dq, dv)
        Y = _join(dq, dv)
        cur = sim.state()
        if self.thermostat:
            if self.thermostat == "rescale":
                vel, f, vmid = rescale_kick(cur.vel, self.K0)
                Y = kick_map(vmid, Y, f)  # the exact map of the momentum-free trajectory
            else:
                pick = np.sort(self._rng_kick.choice(N, size=self._n_draw, replace=False))
                fresh = self._rng_kick.normal(0.0, math.sqrt(self.T0), size=(self._n_draw, D))
                vel, f, vmid = andersen_kick(cur.vel, pick, fresh, self.K0)
                Y = andersen_map(vmid, pick, Y, f)
            cur = _with_velocities(cur, vel)
            sim = Simulation(cur, **self._kw)
        Qm, Rm = np.linalg.qr(Y.T)
        self._Y = np.ascontiguousarray(Qm.T)
        with np.errstate(divide="ignore"):
            logr = np.log(np.abs(np.diag(Rm)))
        if measuring:
            b = self._block_of[self._seg - self._nseg_tr]
            self._blog[b] += logr
            self._btime[b] += sim.time - t0
            nk = {name: int(np.sum(log["kind"] == name)) for name in KIND_CODES}
            self._bcoll[b] += nk["core"] + nk["capture"]
            self._benc[b] += nk["capture"] if sim.wet else nk["core"]
            self._nev += len(log["kind"])
            for name in KIND_CODES:
                self._counts[name] += nk[name]
        self._sim, self._cur = sim, cur
        self._seg += 1
        self._done += ncoll
        self.last_log, self.last_log_r = log, logr

    # -- checkpoints -------------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything needed to continue the run bitwise, as a flat dict.

        Values are numpy arrays and JSON-able scalars or strings only, so the dict can be
        stored with ``np.savez`` (no pickle) and read back with ``np.load``.  Keys:
        ``state.*`` (the engine state, :meth:`SimState.as_arrays`), ``vectors``, the
        block accumulators, counters, the Andersen generator's state, K0, T0, and the
        run's arguments (``config_json``, checked by :meth:`from_state_dict`).
        """
        d = {"state." + key: val for key, val in self._cur.as_arrays().items()}
        d.update({
            "version": np.int64(STATE_VERSION),
            "config_json": _config_json(self._config),
            "vectors": self._Y.copy(),
            "blog": self._blog.copy(), "btime": self._btime.copy(),
            "bcoll": self._bcoll.copy(), "benc": self._benc.copy(),
            "diag": self._diag.copy(),
            "counts_json": json.dumps(self._counts, sort_keys=True),
            "nev": np.int64(self._nev), "seg": np.int64(self._seg),
            "done": np.int64(self._done), "T_start": np.float64(self._T_start),
            "stretch_t": np.float64(self._stretch_t),
            "stretch_c": np.int64(self._stretch_c),
            "K0": np.float64(self.K0), "T0": np.float64(self.T0),
            "rng_kick_json": json.dumps(self._rng_kick.bit_generator.state),
        })
        return d

    @classmethod
    def from_state_dict(cls, d: dict, **kwargs) -> LyapunovRun:
        """Continue a run from :meth:`state_dict` (or ``np.load`` of its ``np.savez``).

        Parameters
        ----------
        d : dict or NpzFile
            The exported run.
        **kwargs
            The arguments the run was started with (all but ``state``); they must
            equal the recorded ones (ParameterError naming the first that differs).

        Returns
        -------
        LyapunovRun
        """
        def text(key):
            raw = np.asarray(d[key]).item() if isinstance(d[key], np.ndarray) else d[key]
            return raw.decode() if isinstance(raw, bytes) else str(raw)

        for key in ("version", "config_json", "vectors"):
            if key not in d:
                raise ParameterError("state_dict", f"missing {key!r}",
                                     "the output of LyapunovRun.state_dict()")
        if int(np.asarray(d["version"])) != STATE_VERSION:
            raise ParameterError("state_dict version", int(np.asarray(d["version"])),
                                 str(STATE_VERSION))
        state = SimState.from_arrays({key[6:]: d[key] for key in d if key.startswith("state.")})
        run = cls(state, **kwargs)
        saved, now = json.loads(text("config_json")), json.loads(_config_json(run._config))
        for key in _CONFIG_KEYS:
            if saved.get(key) != now.get(key):
                raise ParameterError(key, kwargs.get(key, now.get(key)),
                                     f"{saved.get(key)!r}, as recorded in the checkpoint")
        Y = np.array(d["vectors"], dtype=float)
        if Y.shape != run._Y.shape:
            raise ParameterError("vectors", Y.shape, f"shape {run._Y.shape}")
        run._Y = np.ascontiguousarray(Y)
        for key in ("blog", "btime", "bcoll", "benc", "diag"):
            setattr(run, "_" + key, np.array(d[key], dtype=float))
        run._counts = json.loads(text("counts_json"))
        run._nev, run._seg = int(np.asarray(d["nev"])), int(np.asarray(d["seg"]))
        run._done = int(np.asarray(d["done"]))
        run._T_start = float(np.asarray(d["T_start"]))
        run._stretch_t = float(np.asarray(d["stretch_t"]))
        run._stretch_c = int(np.asarray(d["stretch_c"]))
        run.K0, run.T0 = float(np.asarray(d["K0"])), float(np.asarray(d["T0"]))
        run._kw["temperature"] = run.T0
        run._sim = Simulation(state, **run._kw)
        run._cur = state
        run._rng_kick.bit_generator.state = json.loads(text("rng_kick_json"))
        return run

    # -- the result --------------------------------------------------------------------
    def result(self) -> LyapunovResult:
        """The spectrum of the finished run.

        Raises
        ------
        ParameterError
            If the run is not finished (call :meth:`advance` until it returns True).
        """
        if not self.finished:
            raise ParameterError("LyapunovRun", f"at {self._done} of "
                                 f"{self.collisions_total} collisions",
                                 "a finished run (advance() until it returns True)")
        N, blocks = self.n, self.blocks
        blog, btime, bcoll, benc = self._blog, self._btime, self._bcoll, self._benc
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
            collisions=coll, events=self._nev,
            temperature=(float(self._T_start), float(self._cur.temperature())),
            replay_mismatch=tuple(float(x) for x in self._diag), n=N, dim=self.dim,
            density=N / self.volume, counts=dict(self._counts))


def _with_velocities(st: SimState, vel: np.ndarray) -> SimState:
    """The state ``st`` with new velocities (a thermostat kick)."""
    return SimState(dim=st.dim, box=st.box, pos=st.pos, vel=vel, time=st.time,
                    bonds=st.bonds, bond_step=st.bond_step, dissipated=st.dissipated,
                    counters=st.counters, params=st.params, rng_state=st.rng_state,
                    bond_pending=st.bond_pending)


def lyapunov_spectrum(state: SimState, model="dry", eloss: float = 0.0, rcrit: float = 1.0,
                      collisions: int = 10000, k: int | None = None,
                      reortho_every: int | None = None, steps: int = 1,
                      restitution: float = 1.0, blocks: int = 10, transient: int = 0,
                      thermostat=False, seed: int = 0,
                      andersen_fraction: float = 0.1,
                      elastic_speed: float = 0.0) -> LyapunovResult:
    """Lyapunov spectrum by Benettin / QR re-orthonormalisation along an EDMD run.

    ``LyapunovRun(...).run().result()``; use :class:`LyapunovRun` directly to checkpoint.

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
    return LyapunovRun(state, model=model, eloss=eloss, rcrit=rcrit, collisions=collisions,
                       k=k, reortho_every=reortho_every, steps=steps,
                       restitution=restitution, blocks=blocks, transient=transient,
                       thermostat=thermostat, seed=seed, andersen_fraction=andersen_fraction,
                       elastic_speed=elastic_speed).run().result()

