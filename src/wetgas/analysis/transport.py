"""Transport coefficients of the (wet) hard-sphere gas from the engine's event log.

Self-diffusion D (mean-square displacement of unwrapped positions, and the Green–Kubo
integral of the velocity autocorrelation as a second estimator), shear viscosity eta,
bulk viscosity zeta and thermal conductivity kappa (Einstein–Helfand moments), measured
by *replaying* the engine's event log (``Simulation(log_events=True)``): the numba
kernels of the engine are not touched, and every event is cross-checked against the
replayed velocities.

Units: sigma = m = k_B = 1, T the granular temperature of the state (``SimState``), V the
box volume, t the engine's time.

Definitions (derivations in docs/transport.md)
----------------------------------------------
With periodic boundaries the moments are accumulated as *increments*, never from
absolute positions (Allen & Tildesley; DynamO's Einstein–Helfand correlators):

* momentum moment ``G_ab``: between events ``dG_ab = sum_i v_ia v_ib dt``; at an impulsive
  event of the pair (i, j) at separation ``r_ij = d n`` (n the unit normal from i to j,
  d the event radius: sigma for cores and captures, the step radius for a staircase
  step, r_crit for ruptures and reflections at r_crit), ``Delta G_ab = d n_a
  (Delta p_j - Delta p_i)_b / 2``, the minimum-image separation *at the event*;
* energy moment ``G^E_a``: ``dG^E_a = sum_i v_ia e_i dt`` with ``e_i = v_i^2/2 + u_i``,
  u_i half the potential energy of i's bridges (measured as the engine's energy ledger
  does, from the bottom of the well: ``Simulation.bridge_energy``); at an event
  ``Delta G^E_a = d n_a (Delta e_j - Delta e_i) / 2``, where the potential halves cancel,
  so only the kinetic changes enter.  Energy lost at an event (rupture, inelastic core)
  leaves at the pair's midpoint, and a thermostat's kick moves no energy or momentum
  through space: it changes the velocities only.

Then, for t much longer than the correlation times::

    eta   = <[Delta G_xy(t)]^2> / (2 V T t)   (every traceless component: xy, ...,
                                               (G_xx - G_yy)/2, ...)
    zeta  = <[Delta G_p(t) - p V t]^2> / (2 V T t),  G_p = tr G / D
    kappa = <[Delta G^E_x(t)]^2> / (2 V T^2 t)   (every component)
    D_s   = <|Delta r_i(t)|^2> / (2 D t),   D_gk(t) = <v_i(0) . Delta r_i(t)> / D

(``D_gk`` is the running Green–Kubo integral of the velocity autocorrelation, exact in
time since v is piecewise constant).  The slope of each curve is fitted over the lag
window ``[fit_from t_max, t_max]`` in every *block* of the measurement; values and
errors are the mean and standard error over the blocks (scipy.stats).

The mean pressure p comes from the same moment: ``p V = <Delta G_p>/t`` (kinetic part
``N T`` plus the collisional virial), a check on the collisional transfer.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from wetgas._jit import jit
from wetgas.errors import ParameterError, check_range
from wetgas.sim.engine import Simulation
from wetgas.sim.state import SimState
from wetgas.tangent.spectrum import _log_arrays

__all__ = ["TransportMeter", "TransportResult", "shear_components", "piece_end",
           "STATE_VERSION", "YEH_HUMMER_XI"]

#: Version of :meth:`TransportMeter.state_dict`.
STATE_VERSION = 1
#: Yeh & Hummer (J. Phys. Chem. B 108, 15873, 2004), cubic box: D_inf = D_N + xi T/(6 pi eta L).
YEH_HUMMER_XI = 2.837297
#: Accumulated quantities per block and lag.
Q_MSD, Q_VDR, Q_SHEAR, Q_BULK1, Q_BULK2, Q_HEAT = range(6)
N_Q = 6


def shear_components(dim: int) -> int:
    """Independent traceless components of a symmetric D x D tensor: 2 (D = 2), 5 (D = 3)."""
    return (dim - 1) * (dim + 2) // 2


@jit
def _components(G, Ge, D, out):
    """The recorded components of the moments: the traceless shear ones (each with the
    variance 2 V T eta t of G_xy), the pressure moment tr G / D, then G^E."""
    if D == 2:
        out[0] = 0.5 * (G[0, 1] + G[1, 0])
        out[1] = 0.5 * (G[0, 0] - G[1, 1])
        out[2] = 0.5 * (G[0, 0] + G[1, 1])
        out[3] = Ge[0]
        out[4] = Ge[1]
    else:
        out[0] = 0.5 * (G[0, 1] + G[1, 0])
        out[1] = 0.5 * (G[0, 2] + G[2, 0])
        out[2] = 0.5 * (G[1, 2] + G[2, 1])
        out[3] = 0.5 * (G[0, 0] - G[1, 1])
        out[4] = (G[0, 0] + G[1, 1] - 2.0 * G[2, 2]) / (2.0 * math.sqrt(3.0))
        out[5] = (G[0, 0] + G[1, 1] + G[2, 2]) / 3.0
        out[6] = Ge[0]
        out[7] = Ge[1]
        out[8] = Ge[2]


@jit
def _flight(k, t, pos, vel, tl, upot, G, Ge, D):
    """Carry particle k from its last event to time t: position and kinetic moments."""
    dt = t - tl[k]
    if dt != 0.0:
        e = upot[k]
        for a in range(D):
            e += 0.5 * vel[k, a] * vel[k, a]
        for a in range(D):
            pos[k, a] += vel[k, a] * dt
            Ge[a] += vel[k, a] * e * dt
            for b in range(D):
                G[a, b] += vel[k, a] * vel[k, b] * dt
        tl[k] = t


@jit
def _sample(m, t, pos, vel, tl, upot, G, Ge, D, rpos, rvel, rq, comp, acc, cnt, b,
            nshear, misc):
    """Sample m at time t: bring every particle to t, store the ring entries and add
    every lag's increments to block b."""
    N = pos.shape[0]
    for k in range(N):
        _flight(k, t, pos, vel, tl, upot, G, Ge, D)
    _components(G, Ge, D, comp)
    L1 = rq.shape[0]
    s = m % L1
    kin = 0.0
    for k in range(N):
        for a in range(D):
            rpos[s, k, a] = pos[k, a]
            rvel[s, k, a] = vel[k, a]
            kin += 0.5 * vel[k, a] * vel[k, a]
    misc[0] += kin
    misc[1] += 1.0
    nq = comp.shape[0]
    for c in range(nq):
        rq[s, c] = comp[c]
    top = min(L1 - 1, m)
    for lag in range(1, top + 1):
        o = (m - lag) % L1
        msd = 0.0
        vdr = 0.0
        for k in range(N):
            for a in range(D):
                dr = pos[k, a] - rpos[o, k, a]
                msd += dr * dr
                vdr += rvel[o, k, a] * dr
        sh = 0.0
        for c in range(nshear):
            dg = comp[c] - rq[o, c]
            sh += dg * dg
        dp = comp[nshear] - rq[o, nshear]
        he = 0.0
        for c in range(nshear + 1, nq):
            dg = comp[c] - rq[o, c]
            he += dg * dg
        acc[b, lag, 0] += msd
        acc[b, lag, 1] += vdr
        acc[b, lag, 2] += sh
        acc[b, lag, 3] += dp
        acc[b, lag, 4] += dp * dp
        acc[b, lag, 5] += he
        cnt[b, lag] += 1


@jit
def _replay(times, ii, jj, nrm, vib, vjb, via, vja, rad, du, t_end, pos, vel, tl, upot,
            G, Ge, gcoll, D, m, t0, dts, rpos, rvel, rq, comp, acc, cnt, block, nshear,
            misc):
    """Replay one piece of the event log; returns the next sample index.

    misc: [0] sum of kinetic energies at samples, [1] samples, [2] largest velocity
    mismatch |v_replay - v_logged before the event|.
    """
    nev = times.shape[0]
    for e in range(nev):
        t = times[e]
        while t0 + m * dts <= t:
            _sample(m, t0 + m * dts, pos, vel, tl, upot, G, Ge, D, rpos, rvel, rq, comp,
                    acc, cnt, block, nshear, misc)
            m += 1
        i = ii[e]
        j = jj[e]
        _flight(i, t, pos, vel, tl, upot, G, Ge, D)
        _flight(j, t, pos, vel, tl, upot, G, Ge, D)
        dki = 0.0
        dkj = 0.0
        for a in range(D):
            misc[2] = max(misc[2], abs(vel[i, a] - vib[e, a]), abs(vel[j, a] - vjb[e, a]))
            dki += 0.5 * (via[e, a] * via[e, a] - vib[e, a] * vib[e, a])
            dkj += 0.5 * (vja[e, a] * vja[e, a] - vjb[e, a] * vjb[e, a])
        d = rad[e]
        for a in range(D):
            x = d * nrm[e, a]
            Ge[a] += 0.5 * x * (dkj - dki)
            for b in range(D):
                dpb = 0.5 * ((vja[e, b] - vjb[e, b]) - (via[e, b] - vib[e, b]))
                G[a, b] += x * dpb
                if a == b:
                    gcoll[0] += x * dpb
        for a in range(D):
            vel[i, a] = via[e, a]
            vel[j, a] = vja[e, a]
        upot[i] += 0.5 * du[e]
        upot[j] += 0.5 * du[e]
    while t0 + m * dts <= t_end:
        _sample(m, t0 + m * dts, pos, vel, tl, upot, G, Ge, D, rpos, rvel, rq, comp, acc,
                cnt, block, nshear, misc)
        m += 1
    for k in range(pos.shape[0]):
        _flight(k, t_end, pos, vel, tl, upot, G, Ge, D)
    return m


def _potential_changes(log: dict, ucum: np.ndarray) -> np.ndarray:
    """Change of the pair's bridge potential at every logged event (ledger convention:
    ucum[s] in region s, 0 for a free pair)."""
    kind, step = log["kind"], np.asarray(log["step"], dtype=np.int64)
    du = np.zeros(len(kind))
    K = len(ucum) - 1
    for name, before, after in (("step_in", lambda s: ucum[s + 1], lambda s: ucum[s]),
                                ("step_out", lambda s: ucum[s - 1], lambda s: ucum[s]),
                                ("rupture", lambda s: ucum[K - 1] + 0.0 * s,
                                 lambda s: 0.0 * s)):
        sel = kind == name
        if np.any(sel):
            du[sel] = after(step[sel]) - before(step[sel])
    return du


def _pair_potentials(state: SimState, ucum: np.ndarray) -> np.ndarray:
    """u_i: half the ledger potential of every bridge of particle i."""
    u = np.zeros(state.n)
    if len(state.bonds):
        half = 0.5 * ucum[state.bond_step]
        np.add.at(u, state.bonds[:, 0], half)
        np.add.at(u, state.bonds[:, 1], half)
    return u


def piece_end(sim: Simulation, target: int) -> int:
    """Collision count where the piece of ``sim`` that starts now ends: the next of its
    synchronisation points (every ``sim.chunk`` core collisions), its next rescaling kick
    (every ``sim.thermostat_every``, thermostat ``'rescale'`` only) and ``target``."""
    c = sim.counters()["collisions"]
    end = min(target, (c // sim.chunk + 1) * sim.chunk)
    if sim.thermostat == "rescale":
        end = min(end, (c // sim.thermostat_every + 1) * sim.thermostat_every)
    return end


@dataclass
class TransportResult:
    """Transport coefficients of one measurement (:meth:`TransportMeter.result`).

    Every coefficient is the mean over the complete blocks, its ``*_error`` the standard
    error of that mean (None with fewer than two blocks).  Units sigma = m = k_B = 1.

    Attributes
    ----------
    self_diffusion, self_diffusion_error : float
        D from the slope of the mean-square displacement over the fit window.
    self_diffusion_gk, self_diffusion_gk_error : float
        The Green–Kubo running integral <v(0) . Delta r(t)> / D averaged over the window.
    shear_viscosity, bulk_viscosity, thermal_conductivity : float
        eta, zeta, kappa with their ``*_error``.
    pressure : float
        Mean pressure p from the moment (kinetic + collisional); ``pressure_kinetic``
        its kinetic part n T_kin with T_kin = 2 <K> / (D V n) (N, not N - 1, degrees).
    temperature : float
        Mean T = 2 <K> / (D (N - 1)) over the samples.
    density : float
        n sigma^D.
    curves : dict of ndarray
        ``lag_time`` (t_l, shape (L,)), per-particle ``msd``, ``gk`` (D_gk(t)),
        ``shear``, ``bulk`` and ``heat`` (the normalised moments: ``eta(t) t`` etc., i.e.
        <Delta G^2>/(2 V T) ...), each the mean over blocks.
    blocks : int
        Complete blocks used (those long enough to hold a pair at the longest lag).
    fit_window : tuple of float
        (t_lo, t_hi) of the fits.
    time : float
        Measured duration.
    collisions, events : int
        Core collisions and events replayed.
    replay_mismatch : tuple of float
        (largest velocity mismatch of the replay, largest position mismatch at the
        piece ends, modulo the box): round-off.
    """

    self_diffusion: float
    self_diffusion_error: float | None
    self_diffusion_gk: float
    self_diffusion_gk_error: float | None
    shear_viscosity: float
    shear_viscosity_error: float | None
    bulk_viscosity: float
    bulk_viscosity_error: float | None
    thermal_conductivity: float
    thermal_conductivity_error: float | None
    pressure: float
    pressure_kinetic: float
    temperature: float
    density: float
    curves: dict
    blocks: int
    fit_window: tuple
    time: float
    collisions: int
    events: int
    replay_mismatch: tuple


def _mean_error(x: np.ndarray) -> tuple[float, float | None]:
    from scipy import stats

    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return math.nan, None
    return float(np.mean(x)), (float(stats.sem(x)) if x.size >= 2 else None)


class TransportMeter:
    """Measure D, eta, zeta and kappa along a running :class:`Simulation`.

    The meter advances the simulation itself, in *pieces* that end at its
    synchronisation points (every ``sim.chunk`` core collisions) and, with the
    ``'rescale'`` thermostat, at every kick (every ``sim.thermostat_every`` collisions):
    a kick changes the velocities without an event, so the replay takes them from the
    state there.  Without a rescaling thermostat the trajectory is the simulation's
    own; with it the extra synchronisation points make it a trajectory of its own
    (deterministic, and resumed bitwise from :meth:`state_dict`).

    Parameters
    ----------
    sim : Simulation
        Built with ``log_events=True``; its pending log is discarded (the measurement
        starts now, e.g. after a warm-up ``sim.run(...)``).
    sample_interval : float, optional
        Time between samples (default: half the Enskog mean free time 1/nu_E at the
        current T and density).
    lags : int
        Lags per curve, ``>= 4`` (default 200): the curves reach t_max = lags *
        sample_interval, 100 mean free times by default; at moderate density the running
        D(t) is still rising at 50 (nσ³ = 0.5: by ~1 %).
    block_collisions : int, optional
        Core collisions per error block (default 250 N, about 500 mean free times); the
        lag pairs that end in a block are its sample.  Blocks should be several t_max
        long, so that they are nearly independent.
    fit_from : float
        The fits use lags in ``[fit_from t_max, t_max]``, ``0 < fit_from < 1``.
    """

    def __init__(self, sim: Simulation, sample_interval: float | None = None,
                 lags: int = 200, block_collisions: int | None = None,
                 fit_from: float = 0.5):
        if not isinstance(sim, Simulation):
            raise ParameterError("sim", type(sim).__name__, "a wetgas Simulation")
        if not sim.log_events:
            raise ParameterError("log_events", False, "a Simulation(log_events=True): the "
                                 "meter replays the event log")
        if isinstance(lags, bool) or int(lags) != lags or lags < 4:
            raise ParameterError("lags", lags, "an integer >= 4")
        lags = int(lags)
        if block_collisions is None:
            block_collisions = 250 * sim.n
        if (isinstance(block_collisions, bool) or int(block_collisions) != block_collisions
                or block_collisions < 1):
            raise ParameterError("block_collisions", block_collisions, "an integer >= 1")
        check_range("fit_from", fit_from, 0.0, 1.0, lo_open=True, hi_open=True)
        self.sim = sim
        st = sim.state()
        D, N = st.dim, st.n
        if sample_interval is None:
            from wetgas.sim.observables import enskog_collision_frequency

            sample_interval = 0.5 / enskog_collision_frequency(D, st.number_density,
                                                               st.temperature())
        check_range("sample_interval", sample_interval, 0.0, lo_open=True)
        if not math.isfinite(sample_interval):
            raise ParameterError("sample_interval", sample_interval, "a finite time > 0")
        self.dim, self.n, self.volume = D, N, st.volume
        self.lags, self.block_collisions = lags, int(block_collisions)
        self.fit_from, self.dt = float(fit_from), float(sample_interval)
        self.nshear = shear_components(D)
        R = sim.R if sim.wet else np.array([1.0, 1.0])
        self._R = R
        self._ucum = np.concatenate([[0.0], np.cumsum(sim.dE)]) if sim.wet else np.zeros(2)
        if sim.log_events:
            sim.event_log(clear=True)
        self.t0 = st.time
        self.pos = np.ascontiguousarray(st.pos, dtype=float).copy()
        self.vel = np.ascontiguousarray(st.vel, dtype=float).copy()
        self.tl = np.full(N, st.time)
        self.upot = _pair_potentials(st, self._ucum)
        self.G = np.zeros((D, D))
        self.Ge = np.zeros(D)
        self.gcoll = np.zeros(1)
        self.m = 0
        L1 = lags + 1
        self.rpos = np.zeros((L1, N, D))
        self.rvel = np.zeros((L1, N, D))
        self.rq = np.zeros((L1, self.nshear + 1 + D))
        self.acc = np.zeros((1, L1, N_Q))
        self.cnt = np.zeros((1, L1), dtype=np.int64)
        self.misc = np.zeros(3)
        self.pos_mismatch = 0.0
        self.collisions = 0
        self.events = 0
        self.c_start = sim.counters()["collisions"]
        self._comp = np.zeros(self.nshear + 1 + D)

    # -- running ------------------------------------------------------------------------
    def advance(self, collisions: int, progress=None) -> None:
        """Run ``collisions`` more core collisions, measuring.

        Parameters
        ----------
        collisions : int
            Core collisions, ``>= 0``.
        progress : callable, optional
            Called with this meter after every piece.
        """
        if isinstance(collisions, bool) or int(collisions) != collisions or collisions < 0:
            raise ParameterError("collisions", collisions, "an integer >= 0")
        sim = self.sim
        target = sim.counters()["collisions"] + int(collisions)
        while sim.counters()["collisions"] < target:
            self.advance_piece(target)
            if progress is not None:
                progress(self)

    def advance_piece(self, target: int) -> None:
        """Run and replay one piece, towards the absolute core-collision count ``target``
        (it ends at :func:`piece_end`)."""
        sim = self.sim
        done = sim.counters()["collisions"] - self.c_start
        block = done // self.block_collisions
        end = min(piece_end(sim, int(target)),
                  self.c_start + (block + 1) * self.block_collisions)
        c0 = sim.counters()["collisions"]
        reason = sim.run(collisions=end - c0)
        if reason != "collisions":
            raise ParameterError("state", f"a gas without further collisions ({reason})",
                                 "a state that keeps colliding")
        log = sim.event_log(clear=True)
        arrs = _log_arrays(log, self._R, 0.0)
        du = _potential_changes(log, self._ucum)
        t_end = sim.time
        need = block + 1
        if need > self.acc.shape[0]:
            grow = need - self.acc.shape[0]
            self.acc = np.concatenate([self.acc, np.zeros((grow,) + self.acc.shape[1:])])
            self.cnt = np.concatenate([self.cnt, np.zeros((grow, self.cnt.shape[1]),
                                                          dtype=np.int64)])
        D = self.dim
        self.m = _replay(arrs[1], arrs[2], arrs[3], arrs[4][:, :D], arrs[5][:, :D],
                         arrs[6][:, :D], arrs[7][:, :D], arrs[8][:, :D], arrs[9], du,
                         t_end, self.pos, self.vel, self.tl, self.upot, self.G, self.Ge,
                         self.gcoll, D, self.m, self.t0, self.dt, self.rpos, self.rvel,
                         self.rq, self._comp, self.acc, self.cnt, block,
                         self.nshear, self.misc)
        st = sim.state()
        box = st.box
        diff = np.mod(self.pos - st.pos + 0.5 * box, box) - 0.5 * box
        self.pos_mismatch = max(self.pos_mismatch, float(np.max(np.abs(diff))))
        self.vel[:] = st.vel  # the kick (if any) at t_end
        self.collisions += sim.counters()["collisions"] - c0
        self.events += len(arrs[1])

    # -- checkpoints --------------------------------------------------------------------
    _ARRAYS = ("pos", "vel", "tl", "upot", "G", "Ge", "gcoll", "rpos", "rvel", "rq",
               "acc", "cnt", "misc")

    def state_dict(self) -> dict:
        """Everything to continue bitwise: ``state.*`` (the engine state) and the meter's
        arrays and scalars, plain numpy (``np.savez``-able, no pickle)."""
        d = {"state." + k: v for k, v in self.sim.state().as_arrays().items()}
        d.update({"meter." + k: np.array(getattr(self, k)) for k in self._ARRAYS})
        d["meter.json"] = json.dumps({
            "version": STATE_VERSION, "m": self.m, "t0": self.t0, "dt": self.dt,
            "lags": self.lags, "block_collisions": self.block_collisions,
            "fit_from": self.fit_from, "pos_mismatch": self.pos_mismatch,
            "collisions": self.collisions, "events": self.events,
            "c_start": self.c_start}, sort_keys=True)
        return d

    @classmethod
    def from_state_dict(cls, d: dict, **sim_kwargs) -> TransportMeter:
        """Continue from :meth:`state_dict`; ``sim_kwargs`` go to
        :meth:`~wetgas.sim.engine.Simulation.from_state` (``log_events`` is set)."""
        def text(key):
            raw = d[key]
            raw = raw.item() if isinstance(raw, np.ndarray) else raw
            return raw.decode() if isinstance(raw, bytes) else str(raw)

        if "meter.json" not in d:
            raise ParameterError("state_dict", "missing 'meter.json'",
                                 "the output of TransportMeter.state_dict()")
        info = json.loads(text("meter.json"))
        if info.get("version") != STATE_VERSION:
            raise ParameterError("state_dict version", info.get("version"),
                                 str(STATE_VERSION))
        state = SimState.from_arrays({k[6:]: d[k] for k in d if k.startswith("state.")})
        sim = Simulation.from_state(state, log_events=True, **sim_kwargs)
        meter = cls(sim, sample_interval=info["dt"], lags=info["lags"],
                    block_collisions=info["block_collisions"], fit_from=info["fit_from"])
        for k in cls._ARRAYS:
            setattr(meter, k, np.array(d["meter." + k]))
        meter.m, meter.t0 = int(info["m"]), float(info["t0"])
        meter.pos_mismatch = float(info["pos_mismatch"])
        meter.collisions, meter.events = int(info["collisions"]), int(info["events"])
        meter.c_start = int(info["c_start"])
        return meter

    # -- the result ---------------------------------------------------------------------
    def result(self) -> TransportResult:
        """The coefficients from the complete blocks so far (see :class:`TransportResult`)."""
        D, N, V, L = self.dim, self.n, self.volume, self.lags
        nb = min(self.collisions // self.block_collisions, self.acc.shape[0])  # complete
        kin = self.misc[0] / max(self.misc[1], 1.0)
        T = 2.0 * kin / (D * (N - 1))
        t_meas = self.tl[0] - self.t0
        lag_t = np.arange(1, L + 1) * self.dt
        lo = max(1, int(math.ceil(self.fit_from * L)))
        window = slice(lo - 1, L)
        # a block shorter than t_max has no pair at the longest lags: it cannot be fitted
        full = np.flatnonzero(self.cnt[:nb, L] > 0)
        nb = len(full)
        acc = self.acc[full, 1:, :]
        cnt = np.maximum(self.cnt[full, 1:], 1)[:, :, None]
        mean = acc / cnt
        # the pressure from the whole measurement: p V t = G_p(t) - G_p(0)
        g_p = np.trace(self.G) / D
        pV = g_p / t_meas if t_meas > 0 else math.nan
        curves = {
            "msd": mean[:, :, Q_MSD] / N,
            "gk": mean[:, :, Q_VDR] / (N * D),
            "shear": mean[:, :, Q_SHEAR] / (self.nshear * 2.0 * V * T),
            "bulk": (mean[:, :, Q_BULK2] - 2.0 * pV * lag_t * mean[:, :, Q_BULK1]
                     + (pV * lag_t) ** 2) / (2.0 * V * T),
            "heat": mean[:, :, Q_HEAT] / (D * 2.0 * V * T * T),
        }
        tw = lag_t[window]

        def slopes(y):
            from scipy import stats

            return np.array([stats.linregress(tw, row[window]).slope for row in y])

        ds, dse = _mean_error(slopes(curves["msd"]) / (2 * D)) if nb else (math.nan, None)
        dg, dge = _mean_error(curves["gk"][:, window].mean(axis=1)) if nb else (math.nan, None)
        res = {}
        for key in ("shear", "bulk", "heat"):
            res[key] = _mean_error(slopes(curves[key])) if nb else (math.nan, None)
        return TransportResult(
            self_diffusion=ds, self_diffusion_error=dse,
            self_diffusion_gk=dg, self_diffusion_gk_error=dge,
            shear_viscosity=res["shear"][0], shear_viscosity_error=res["shear"][1],
            bulk_viscosity=res["bulk"][0], bulk_viscosity_error=res["bulk"][1],
            thermal_conductivity=res["heat"][0], thermal_conductivity_error=res["heat"][1],
            pressure=pV / V, pressure_kinetic=2.0 * kin / (D * V), temperature=T,
            density=N / V,
            curves={"lag_time": lag_t, **{k: (v.mean(axis=0) if nb else v[:0].sum(axis=0))
                                          for k, v in curves.items()}},
            blocks=int(nb), fit_window=(float(tw[0]), float(tw[-1])), time=float(t_meas),
            collisions=int(self.collisions), events=int(self.events),
            replay_mismatch=(float(self.misc[2]), float(self.pos_mismatch)))
