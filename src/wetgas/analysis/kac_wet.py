"""Lyapunov spectrum of the WET Kac process: exact binary bridge cycles, uncorrelated partners.

The measured B of the wet gas exceeds the analytic theory's wet increment (docs/tangent.md).
Two causes are possible: correlations between cycles (captures on bridged grains, slow
grains after a rupture: violations of molecular chaos), or the stretching of the exact
binary cycles (bound pairs above all) that the theory's velocity-space picture gets wrong.
This process keeps the second exactly and removes the first: partners are drawn as in the
Kac/Bird process of :mod:`wetgas.analysis.kac_lyapunov`, every bridge then runs its own
exact square-well cycle (minimal capillary model, sigma = m = 1, reduced mass 1/2).

Model
-----
* Random contacts: every pair that is NOT bridged touches at the rate S n |v_i - v_j| / N
  (majorant thinning with 2 max |v|; after every velocity change the pending candidate is
  redrawn, which memorylessness allows), impact parameter uniform in the cross-section,
  elastic core rule.  The contact forms a bridge (log kind capture, radius 1) whose
  relative position starts at r = sigma n and is streamed lazily,
  r(t) = r0 + (v_j - v_i)(t - t0).
* Bridged grains keep touching other grains at random: a grain may carry several bridges,
  each with its own r.  This is a tree-like cluster model: the relative positions of
  different bridges are independent numbers, not the differences of common positions.
* Each bridge's own events are deterministic: moving in and reaching |r| = sigma, an
  elastic core (kind core, radius 1); moving out and reaching |r| = r_crit, a rupture if
  the radial kinetic energy v_r^2 / 4 exceeds E_loss (v_r' = sqrt(v_r^2 - 4 E_loss), the
  bridge removed, radius r_crit), else a reflection (v_r' = -v_r, radius r_crit).
* The rescaling thermostat (optional, on by default) removes the mean velocity and
  restores the initial kinetic energy every ``kick_every`` collisions (contacts + cores,
  default N // 4); the tangent vectors take its exact linearisation
  (:func:`wetgas.tangent.spectrum.kick_map`), which annihilates the energy direction
  (one exponent -inf, outside the k = D N - D - 1 computed here).
* Two switches take the model apart (both True by default, the model above):
  ``bridged_captures=False`` makes a random contact of a grain that already carries a
  bridge an elastic core collision (log kind core, radius 1, no slot) that forms no new
  bridge: no captures on bridged grains, the hit on the bound pair stays.
  ``binding=False`` releases a sub-threshold arrival at r_crit without loss (log kind
  rupture with v_r' = v_r, the bridge removed) instead of reflecting it: no bound cycles,
  the losses of the scattering cycles unchanged.
* A third switch (off by default) puts one piece of geometry back: with ``shielding=True``
  a contact is rejected when a bridge partner hides it, i.e. when the incoming grain's
  straight path back in time passes through a partner of the grain it touches.  A bridged
  pair then presents the union of its grains' cross-sections, not their sum, and lives
  correspondingly longer (docs/assumptions.md, "Shielding").

The log is in the replay's array form, so :func:`wetgas.tangent._kernels.replay` carries the
tangent vectors through it with the exact pair maps (the logged normal and radius; the F'
rule of each kind); the segment / QR / precision-guard loop is that of
:mod:`wetgas.analysis.kac_lyapunov`, with the kicks applied inside the segments.

Outputs are normalised as the EDMD wet runs are: ``h / (N nu_enc)`` with nu_enc counting
random contacts (captures, i.e. new bridges, and with ``bridged_captures=False`` the
contacts that formed none), and ``h / (N nu_all)`` with every core collision (captures and the
bridges' internal cores).  Checks: tests/analysis/test_kac_wet.py.

Other estimators run the process through its public interface: :class:`WetKacProcess`
(``generate`` returns a :class:`WetKacStretch`: the log, the kicks, the collisions made
and the counters' increments), :func:`check_parameters`, :func:`check_clusters`,
:func:`contact_rate` and :func:`kick_interval` (as :mod:`wetgas.analysis.kac_transport`
does).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wetgas._jit import jit
from wetgas.analysis.chaos import contact_normal, draw_pair
from wetgas.analysis.kac_lyapunov import (
    MAX_SPREAD,
    TARGET_FRACTION,
    _Replay,
    _spread,
    progress_info,
    run_parameters,
)
from wetgas.errors import ParameterError, check_range
from wetgas.tangent import _blas
from wetgas.tangent import _kernels as TK
from wetgas.tangent.spectrum import kick_map

# slots of the kernel's counters (cumulative; the caller differences them)
C_CAPTURE, C_CORE, C_RUPTURE, C_REFLECT = 0, 1, 2, 3
C_CAP_BRIDGED = 4          # captures where i or j already carried a bridge
C_FREE_FIRST, C_FREE_BOUND = 5, 6   # free captures resolved at r_crit / bound there
C_ALL_FIRST, C_ALL_BOUND = 7, 8     # every capture resolved at r_crit / bound there
C_SINCE_KICK = 9           # collisions since the last kick
C_CONTACT_DRY = 10         # contacts on bridged grains that formed no bridge (switch off)
C_RELEASE = 11             # sub-threshold arrivals at r_crit released without loss
C_SHIELDED = 12            # contacts rejected as hidden behind a bridge partner
N_COUNTERS = 13
#: The clusters' geometry of the kinetic prediction (``theory kse --stretching kinetic``,
#: ``reproduce``): compact clusters match the measured maps as well as trees up to
#: E_loss/T = 0.1 and better beyond (docs/kse-map.md, "Compact clusters").
PREDICTION_CLUSTERS = "compact"
# pending first arrival at r_crit of a bridge: 0 none, 1 free capture, 2 on a bridged grain
_FIRST_NONE, _FIRST_FREE, _FIRST_BRIDGED = 0, 1, 2


@dataclass
class KacWetResult:
    """Result of :func:`kac_wet_lyapunov` (units sigma = m = 1, initial T = 1).

    Attributes
    ----------
    exponents, exponent_errors : ndarray, shape (k,)
        Lyapunov exponents (1 / time) and standard errors of block means.
    h_enc, h_enc_error : float
        Sum of the positive exponents over N nu_enc (nu_enc: random contacts, which are
        all captures unless ``bridged_captures=False``; 2 per grain-encounter pair, as in
        the EDMD runs) and its block error.
    h_all, h_all_error : float
        The same over N nu_all (every core collision: contacts and internal cores).
    kick_term : float
        k sum(ln f) over the kicks, per N nu_enc: what the rescaling thermostat adds to
        ``h_enc`` (every kick leaves the vectors with p . dp = 0, where its map is f times
        the identity, so the k-volume grows by f^k; docs/assumptions.md derives it as
        about E_loss / 2T per encounter).  ``h_enc - kick_term`` is the comparison with
        the theory, which has no thermostat.
    bound_fraction, bound_fraction_error : float
        Captures bound at their first arrival at r_crit (sub-threshold: reflected, or
        with ``binding=False`` released without loss), all captures.
    bound_fraction_free, bound_fraction_free_error : float
        The same for captures of two grains that carried no bridge (binomial errors).
    bridged_capture_fraction : float
        Captures in which one of the grains already carried a bridge.
    dry_contact_fraction : float
        Random contacts that formed no bridge (0 unless ``bridged_captures=False``).
    cores_per_capture : float
        Internal cores of the bridges per capture.
    ruptures_per_capture, releases_per_capture : float
        Lossy ruptures and no-loss releases (``binding=False``) per capture.
    shielded_fraction : float
        Accepted contact candidates that a bridge partner hid (0 unless ``shielding``).
    bridged_captures, binding, shielding : bool
        The switches (module docstring).
    clusters : str
        The clusters' geometry, 'tree' or 'compact'.
    dim, n, density, eloss, rcrit, thermostat, collisions, captures, time, qr_every,
    worst_spread, redone, blocks
        The run (``collisions``: contacts + cores measured; ``time``: measured duration).
    """

    exponents: np.ndarray
    exponent_errors: np.ndarray
    h_enc: float
    h_enc_error: float
    h_all: float
    h_all_error: float
    kick_term: float
    bound_fraction: float
    bound_fraction_error: float
    bound_fraction_free: float
    bound_fraction_free_error: float
    bridged_capture_fraction: float
    dry_contact_fraction: float
    cores_per_capture: float
    ruptures_per_capture: float
    releases_per_capture: float
    shielded_fraction: float
    bridged_captures: bool
    binding: bool
    shielding: bool
    clusters: str
    dim: int
    n: int
    density: float
    eloss: float
    rcrit: float
    thermostat: bool
    collisions: int
    captures: int
    time: float
    qr_every: int
    worst_spread: float
    redone: int
    blocks: int


class WetKacState:
    """The process' state between generated stretches (velocities, bridges, counters).

    Bridges live in slots 0 .. nb - 1 (a removed one is replaced by the last), ``slot``
    maps a pair to its slot (-1: not bridged); ``r0`` (slots, D) is the relative position
    x_j - x_i at time ``t0``; ``first`` marks a pending first arrival at r_crit.
    """

    def __init__(self, vel: np.ndarray):
        N, D = vel.shape
        m = N * (N - 1) // 2
        self.vel = np.array(vel, dtype=float)  # a copy: the kernel moves it on
        self.now = np.zeros(1)
        self.nb = np.zeros(1, dtype=np.int64)
        self.bi = np.zeros(m, dtype=np.int64)
        self.bj = np.zeros(m, dtype=np.int64)
        self.r0 = np.zeros((m, D))
        self.t0 = np.zeros(m)
        self.first = np.zeros(m, dtype=np.int64)
        self.slot = np.full((N, N), -1, dtype=np.int64)
        self.deg = np.zeros(N, dtype=np.int64)
        self.count = np.zeros(N_COUNTERS, dtype=np.int64)
        self.lastp = np.full(N, -1, dtype=np.int64)  # each grain's partner in its last event
        self.K0 = 0.5 * float(np.sum(self.vel * self.vel))
        # clusters='compact': positions, cluster labels (a free grain: its own), the next
        # unused label, and each bridge's pending first arrival by pair
        self.x = np.zeros((N, D))
        self.cl = np.arange(N, dtype=np.int64)
        self.nextlab = np.full(1, N, dtype=np.int64)
        self.firstm = np.zeros((N, N), dtype=np.int64)

    def arrays(self):
        return (self.vel, self.now, self.nb, self.bi, self.bj, self.r0, self.t0, self.first,
                self.slot, self.deg, self.count, self.lastp)


@jit
def _bridge_next(s, vel, bi, bj, r0, t0, rcrit):
    """Time and kind (core / outer) of slot s's next own event from its state at t0."""
    i = bi[s]
    j = bj[s]
    D = vel.shape[1]
    a = 0.0
    b = 0.0
    rr = 0.0
    for d in range(D):
        u = vel[j, d] - vel[i, d]
        a += u * u
        b += r0[s, d] * u
        rr += r0[s, d] * r0[s, d]
    if a == 0.0:
        return np.inf, TK.T_REFLECT
    if b < 0.0:  # moving in: the core first, if the line meets it
        c1 = rr - 1.0
        disc = b * b - a * c1
        if disc > 0.0:
            return t0[s] + max(c1 / (-b + math.sqrt(disc)), 0.0), TK.T_CORE
    cr = rr - rcrit * rcrit  # <= 0 inside; the larger root of |r + u s| = r_crit
    q = math.sqrt(max(b * b - a * cr, 0.0))
    if b <= 0.0:
        s_out = (-b + q) / a
    else:  # the stable form of the same root (no cancellation)
        s_out = -cr / (b + q)
    return t0[s] + max(s_out, 0.0), TK.T_RUPTURE


@jit
def _rebase(p, t, vel, nb, bi, bj, r0, t0):
    """Stream the bridges of grain p to time t with the current velocities."""
    D = vel.shape[1]
    for s in range(nb[0]):
        if bi[s] == p or bj[s] == p:
            dt = t - t0[s]
            if dt != 0.0:
                for d in range(D):
                    r0[s, d] += (vel[bj[s], d] - vel[bi[s], d]) * dt
                t0[s] = t


@jit
def _renext(p, vel, nb, bi, bj, r0, t0, rcrit, tnext, knext):
    for s in range(nb[0]):
        if bi[s] == p or bj[s] == p:
            tnext[s], knext[s] = _bridge_next(s, vel, bi, bj, r0, t0, rcrit)


@jit
def _speed_max(vel):
    vmax = 0.0
    for p in range(vel.shape[0]):
        s = 0.0
        for d in range(vel.shape[1]):
            s += vel[p, d] * vel[p, d]
        vmax = max(vmax, math.sqrt(s))
    return vmax


@jit
def _new_bridge(i, j, n, tnow, nb, bi, bj, r0, t0, first, slot, deg, w):
    """Open a bridge of pair (i, j) in the next slot, r = sigma n at tnow, first mark w."""
    s = nb[0]
    nb[0] += 1
    bi[s] = i
    bj[s] = j
    for d in range(r0.shape[1]):
        r0[s, d] = n[d]
    t0[s] = tnow
    first[s] = w
    slot[i, j] = s
    slot[j, i] = s
    deg[i] += 1
    deg[j] += 1


@jit
def _ray_meets(a, w):
    """Whether two grains at relative position a (sigma = 1) and relative velocity w,
    flown back in time on straight lines, overlapped: |a - w s| < 1 for some s >= 0."""
    aa = 0.0
    aw = 0.0
    ww = 0.0
    for d in range(a.shape[0]):
        aa += a[d] * a[d]
        aw += a[d] * w[d]
        ww += w[d] * w[d]
    if aa < 1.0:
        return True
    return aw > 0.0 and ww > 0.0 and aa - aw * aw / ww < 1.0


@jit
def _shielded(i, j, n, vel, nb, bi, bj, r0, slot):
    """Whether the contact i -> j (normal n from i to j, |x_j - x_i| = sigma) is hidden by
    a bridge partner: i's straight path before the contact passes through a partner p of
    j (or j's through a partner of i).  Each bridge's r0 (streamed to now) places the
    partner; partners bridged to both grains are skipped (a chain, not a shadow)."""
    D = vel.shape[1]
    a = np.empty(D)
    w = np.empty(D)
    for s in range(nb[0]):
        for side in range(2):
            c = j if side == 0 else i  # the contacted grain whose partner may shield
            o = i if side == 0 else j  # the grain that flies in
            if bi[s] == c:
                p = bj[s]
                sg = 1.0
            elif bj[s] == c:
                p = bi[s]
                sg = -1.0
            else:
                continue
            if p == o or slot[o, p] >= 0:
                continue
            # x_o - x_c = -n (o = i) or +n (o = j); x_p - x_c = sg r0
            sn = -1.0 if side == 0 else 1.0
            for d in range(D):
                a[d] = sn * n[d] - sg * r0[s, d]
                w[d] = vel[o, d] - vel[p, d]
            if _ray_meets(a, w):
                return True
    return False


@jit
def _arrival(vr, eloss, binding, mark, count):
    """A bridge's arrival at r_crit with radial speed vr > 0: a rupture if v_r^2 / 4 >
    E_loss, else a reflection (or, without ``binding``, a release that changes nothing);
    the counters, and the first-arrival statistics of a bridge marked ``mark``.  Returns
    the event's kind and v_r after it."""
    sub = 0.25 * vr * vr <= eloss
    if not sub:
        code = TK.T_RUPTURE
        vr2 = math.sqrt(vr * vr - 4.0 * eloss)
        count[C_RUPTURE] += 1
    elif binding:
        code = TK.T_REFLECT
        vr2 = -vr
        count[C_REFLECT] += 1
    else:  # released as it arrives: no velocity change, the replay skips it
        code = TK.T_RUPTURE
        vr2 = vr
        count[C_RELEASE] += 1
    if mark != _FIRST_NONE:
        bound = 1 if sub else 0
        count[C_ALL_FIRST] += 1
        count[C_ALL_BOUND] += bound
        if mark == _FIRST_FREE:
            count[C_FREE_FIRST] += 1
            count[C_FREE_BOUND] += bound
    return code, vr2


@jit
def _apply(ne, code, tnow, i, j, radius, n, dv, vel, kind, t, ii, jj, nrm, vib, vjb, via,
           vja, rad):
    """Change v_j - v_i along n by dv (equal masses) and write log entry ``ne``."""
    kind[ne] = code
    t[ne] = tnow
    ii[ne] = i
    jj[ne] = j
    rad[ne] = radius
    for d in range(vel.shape[1]):
        nrm[ne, d] = n[d]
        vib[ne, d] = vel[i, d]
        vjb[ne, d] = vel[j, d]
        vel[i, d] -= 0.5 * dv * n[d]
        vel[j, d] += 0.5 * dv * n[d]
        via[ne, d] = vel[i, d]
        vja[ne, d] = vel[j, d]


@jit
def _kick(vel, K0, nk, after, kick_e, kick_f, kick_vm):
    """The rescaling thermostat: remove the mean velocity, restore the kinetic energy K0;
    kick ``nk`` (after event ``after``) logged with its factor and the velocities before."""
    N, D = vel.shape
    for d in range(D):
        mean = 0.0
        for p in range(N):
            mean += vel[p, d]
        mean /= N
        for p in range(N):
            vel[p, d] -= mean
    kin = 0.0
    for p in range(N):
        for d in range(D):
            kin += 0.5 * vel[p, d] * vel[p, d]
    f = math.sqrt(K0 / kin)
    kick_e[nk] = after
    kick_f[nk] = f
    for p in range(N):
        for d in range(D):
            kick_vm[nk, p, d] = vel[p, d]
            vel[p, d] *= f


@jit
def _wet_kernel(vel, now, nb, bi, bj, r0, t0, first, slot, deg, count, lastp, n_coll,
                max_events, lam, rcrit, eloss, kick_every, K0, rng, bridged_captures, binding,
                repeat_pairs, shielding):
    """Generate events until ``n_coll`` collisions (contacts + cores) or ``max_events``.

    ``bridged_captures``, ``binding``, ``repeat_pairs`` and ``shielding`` are the model's
    switches (module docstring; without ``repeat_pairs`` a pair whose grains' last events
    were with each other, e.g. a pair that has just ruptured, gets no random contact until
    one of them has met another grain).

    The state arrays are updated in place (``now`` and the bridges end streamed to the
    last event's time).  Returns the log (replay form) and the kicks: the index of the
    event after which each came, its factor f and the mean-free velocities before it.
    """
    N, D = vel.shape
    M = max_events
    kind = np.zeros(M, dtype=np.int64)
    t = np.zeros(M)
    ii = np.zeros(M, dtype=np.int64)
    jj = np.zeros(M, dtype=np.int64)
    nrm = np.zeros((M, D))
    vib = np.zeros((M, D))
    vjb = np.zeros((M, D))
    via = np.zeros((M, D))
    vja = np.zeros((M, D))
    rad = np.ones(M)
    K = n_coll // kick_every + 2 if kick_every > 0 else 1  # kicks at most
    kick_e = np.zeros(K, dtype=np.int64)
    kick_f = np.zeros(K)
    kick_vm = np.zeros((K, N, D))
    nk = 0
    m = bi.shape[0]
    tnext = np.full(m, np.inf)
    knext = np.zeros(m, dtype=np.int64)
    for s in range(nb[0]):
        tnext[s], knext[s] = _bridge_next(s, vel, bi, bj, r0, t0, rcrit)
    vmax = _speed_max(vel)
    npairs = 0.5 * N * (N - 1)
    g = np.empty(D)
    e = np.empty(D)
    n = np.empty(D)
    tnow = now[0]
    ne = 0
    nc = 0
    while nc < n_coll and ne < M:
        gmax = 2.0 * vmax
        t_cand = tnow + rng.exponential(1.0 / (npairs * lam * gmax))
        sb = -1
        tb = np.inf
        for s in range(nb[0]):
            if tnext[s] < tb:
                tb = tnext[s]
                sb = s
        if tb < t_cand:  # a bridge's own event (the candidate is redrawn after it)
            tnow = tb
            own = sb
            i = bi[sb]
            j = bj[sb]
            _rebase(i, tnow, vel, nb, bi, bj, r0, t0)
            _rebase(j, tnow, vel, nb, bi, bj, r0, t0)
            rn = 0.0
            for d in range(D):
                rn += r0[sb, d] * r0[sb, d]
            rn = math.sqrt(rn)
            vr = 0.0
            for d in range(D):
                n[d] = r0[sb, d] / rn
                vr += (vel[j, d] - vel[i, d]) * n[d]
            if knext[sb] == TK.T_CORE:
                code = TK.T_CORE
                radius = 1.0
                vr2 = -vr
                count[C_CORE] += 1
            else:
                radius = rcrit
                code, vr2 = _arrival(vr, eloss, binding, first[sb], count)
                first[sb] = _FIRST_NONE
        else:
            tnow = t_cand
            own = -1
            i, j, gn = draw_pair(vel, rng, g)
            if slot[i, j] >= 0:
                continue  # a bridged pair has no random contacts
            if rng.random() * gmax >= gn:
                continue
            if not repeat_pairs and lastp[i] == j and lastp[j] == i:
                continue
            contact_normal(g, gn, rng, e, n)  # i -> j, approaching
            vr = 0.0
            for d in range(D):
                vr -= g[d] * n[d]
            code = TK.T_CAPTURE
            radius = 1.0
            vr2 = -vr
            _rebase(i, tnow, vel, nb, bi, bj, r0, t0)
            _rebase(j, tnow, vel, nb, bi, bj, r0, t0)
            on_bridged = deg[i] > 0 or deg[j] > 0
            if shielding and on_bridged and _shielded(i, j, n, vel, nb, bi, bj, r0, slot):
                count[C_SHIELDED] += 1
                continue
            if on_bridged and not bridged_captures:
                code = TK.T_CORE  # the elastic hit alone: no bridge, no slot
                count[C_CONTACT_DRY] += 1
            else:
                count[C_CAPTURE] += 1
                if on_bridged:
                    count[C_CAP_BRIDGED] += 1
                _new_bridge(i, j, n, tnow, nb, bi, bj, r0, t0, first, slot, deg,
                            _FIRST_BRIDGED if on_bridged else _FIRST_FREE)
        # the velocity change along n and the log
        dv = vr2 - vr
        _apply(ne, code, tnow, i, j, radius, n, dv, vel, kind, t, ii, jj, nrm, vib, vjb, via,
               vja, rad)
        ne += 1
        lastp[i] = j
        lastp[j] = i
        for p in (i, j):
            sp = 0.0
            for d in range(D):
                sp += vel[p, d] * vel[p, d]
            vmax = max(vmax, math.sqrt(sp))
        if code == TK.T_RUPTURE:
            s = slot[i, j]
            last = nb[0] - 1
            if s != last:  # the last slot moves into the freed one
                bi[s] = bi[last]
                bj[s] = bj[last]
                for d in range(D):
                    r0[s, d] = r0[last, d]
                t0[s] = t0[last]
                first[s] = first[last]
                tnext[s] = tnext[last]
                knext[s] = knext[last]
                slot[bi[s], bj[s]] = s
                slot[bj[s], bi[s]] = s
            nb[0] = last
            slot[i, j] = -1
            slot[j, i] = -1
            deg[i] -= 1
            deg[j] -= 1
        elif own >= 0:  # an own core or reflection
            for d in range(D):  # back on the nominal sphere: no drift of |r|
                r0[own, d] = radius * n[d]
        _renext(i, vel, nb, bi, bj, r0, t0, rcrit, tnext, knext)
        _renext(j, vel, nb, bi, bj, r0, t0, rcrit, tnext, knext)
        if code == TK.T_CORE or code == TK.T_CAPTURE:
            nc += 1
            count[C_SINCE_KICK] += 1
            if kick_every > 0 and count[C_SINCE_KICK] >= kick_every:
                count[C_SINCE_KICK] = 0
                for p in range(N):
                    _rebase(p, tnow, vel, nb, bi, bj, r0, t0)
                _kick(vel, K0, nk, ne - 1, kick_e, kick_f, kick_vm)
                nk += 1
                for s in range(nb[0]):
                    tnext[s], knext[s] = _bridge_next(s, vel, bi, bj, r0, t0, rcrit)
                vmax = _speed_max(vel)
    for p in range(N):
        _rebase(p, tnow, vel, nb, bi, bj, r0, t0)
    now[0] = tnow
    return ((kind[:ne], t[:ne], ii[:ne], jj[:ne], nrm[:ne], vib[:ne], vjb[:ne], via[:ne],
             vja[:ne], rad[:ne]), kick_e[:nk], kick_f[:nk], kick_vm[:nk])


@jit
def _pair_next(p, q, x, vel, bonded, rcrit):
    """Time from now to pair (p, q)'s next event inside a compact cluster, and its kind:
    a core at |r| = sigma (bonded or not), or, bonded only, the arrival at r_crit."""
    D = vel.shape[1]
    a = 0.0
    b = 0.0
    rr = 0.0
    for d in range(D):
        u = vel[q, d] - vel[p, d]
        r = x[q, d] - x[p, d]
        a += u * u
        b += r * u
        rr += r * r
    if a == 0.0:
        return np.inf, TK.T_REFLECT
    if b < 0.0:
        c1 = rr - 1.0
        disc = b * b - a * c1
        if disc > 0.0:
            return max(c1 / (-b + math.sqrt(disc)), 0.0), TK.T_CORE
    if not bonded:
        return np.inf, TK.T_CORE
    cr = rr - rcrit * rcrit
    qq = math.sqrt(max(b * b - a * cr, 0.0))
    s_out = (-b + qq) / a if b <= 0.0 else -cr / (b + qq)
    return max(s_out, 0.0), TK.T_RUPTURE


@jit
def _renext_cluster(members, nm, x, vel, slot, cl, rcrit, tnow, tev, kev):
    """Next events of every pair among ``members[:nm]`` that share a cluster (others: inf)."""
    for a in range(nm):
        p = members[a]
        for c in range(nm):
            q = members[c]
            if q <= p:
                continue
            if cl[p] == cl[q]:
                dt, kk = _pair_next(p, q, x, vel, slot[p, q] >= 0, rcrit)
                tev[p, q] = tnow + dt
                kev[p, q] = kk
            else:
                tev[p, q] = np.inf
            tev[q, p] = tev[p, q]


@jit
def _members(c1, c2, cl, out):
    """Grains of clusters c1 and c2 into ``out``; their number."""
    m = 0
    for p in range(cl.shape[0]):
        if cl[p] == c1 or cl[p] == c2:
            out[m] = p
            m += 1
    return m


@jit
def _cluster_kernel(vel, now, x, cl, nextlab, slot, deg, firstm, count, lastp, n_coll,
                    max_events, lam, rcrit, eloss, kick_every, K0, rng, binding,
                    repeat_pairs):
    """The wet Kac process with compact clusters (``clusters='compact'``, module docstring).

    Grains carry positions ``x`` (N, D) streamed with the velocities; ``cl`` labels the
    connected components of the bridge graph (a free grain: a cluster of one).  Pairs of
    one cluster move deterministically: cores at sigma (a contact of two unbridged grains
    of a cluster is a capture), reflections or ruptures of bridges at r_crit.  Grains of
    different clusters meet only by random contacts; the contacted clusters are joined
    rigidly (the smaller one moved) with the contact at sigma along the drawn normal, and
    the contact is rejected (counted as shielded) when any other pair of their grains
    overlaps or, flown back on straight lines, overlapped.  ``slot[p, q] >= 0`` marks a
    bridge, ``firstm`` its pending first arrival at r_crit.  Same log, kicks and counters
    as :func:`_wet_kernel`.
    """
    N, D = vel.shape
    M = max_events
    kind = np.zeros(M, dtype=np.int64)
    t = np.zeros(M)
    ii = np.zeros(M, dtype=np.int64)
    jj = np.zeros(M, dtype=np.int64)
    nrm = np.zeros((M, D))
    vib = np.zeros((M, D))
    vjb = np.zeros((M, D))
    via = np.zeros((M, D))
    vja = np.zeros((M, D))
    rad = np.ones(M)
    K = n_coll // kick_every + 2 if kick_every > 0 else 1  # kicks at most
    kick_e = np.zeros(K, dtype=np.int64)
    kick_f = np.zeros(K)
    kick_vm = np.zeros((K, N, D))
    nk = 0
    tev = np.full((N, N), np.inf)
    kev = np.zeros((N, N), dtype=np.int64)
    allp = np.arange(N)
    members = np.empty(N, dtype=np.int64)
    seen = np.zeros(N, dtype=np.bool_)
    stack = np.empty(N, dtype=np.int64)
    tnow = now[0]
    _renext_cluster(allp, N, x, vel, slot, cl, rcrit, tnow, tev, kev)
    vmax = _speed_max(vel)
    npairs = 0.5 * N * (N - 1)
    g = np.empty(D)
    e = np.empty(D)
    n = np.empty(D)
    shift = np.empty(D)
    rel = np.empty(D)
    w = np.empty(D)
    ne = 0
    nc = 0
    while nc < n_coll and ne < M:
        gmax = 2.0 * vmax
        t_cand = tnow + rng.exponential(1.0 / (npairs * lam * gmax))
        pb = -1
        qb = -1
        tb = np.inf
        for p in range(N):
            for q in range(p + 1, N):
                if tev[p, q] < tb:
                    tb = tev[p, q]
                    pb = p
                    qb = q
        internal = tb < t_cand
        dt = (tb if internal else t_cand) - tnow
        if dt != 0.0:  # a rejected candidate, too, has used up its time (thinning)
            for p in range(N):
                for d in range(D):
                    x[p, d] += vel[p, d] * dt
        tnow = tb if internal else t_cand
        if not internal:
            i, j, gn = draw_pair(vel, rng, g)
            if slot[i, j] >= 0 or cl[i] == cl[j]:
                continue  # a cluster's own pairs meet by its geometry, not at random
            if rng.random() * gmax >= gn:
                continue
            if not repeat_pairs and lastp[i] == j and lastp[j] == i:
                continue
        merged = False
        split = False
        if internal:
            i = pb
            j = qb
            rn = 0.0
            for d in range(D):
                rn += (x[j, d] - x[i, d]) ** 2
            rn = math.sqrt(rn)
            vr = 0.0
            for d in range(D):
                n[d] = (x[j, d] - x[i, d]) / rn
                vr += (vel[j, d] - vel[i, d]) * n[d]
            if kev[i, j] == TK.T_CORE:
                radius = 1.0
                vr2 = -vr
                if slot[i, j] >= 0:
                    code = TK.T_CORE
                    count[C_CORE] += 1
                else:  # two unbridged grains of one cluster touch: a capture
                    code = TK.T_CAPTURE
                    count[C_CAPTURE] += 1
                    count[C_CAP_BRIDGED] += 1
                    slot[i, j] = 1
                    slot[j, i] = 1
                    deg[i] += 1
                    deg[j] += 1
                    firstm[i, j] = _FIRST_BRIDGED
            else:
                radius = rcrit
                code, vr2 = _arrival(vr, eloss, binding, firstm[i, j], count)
                firstm[i, j] = _FIRST_NONE
        else:
            contact_normal(g, gn, rng, e, n)  # i -> j, approaching
            vr = 0.0
            for d in range(D):
                vr -= g[d] * n[d]
            ci = cl[i]
            cj = cl[j]
            si = 0
            sj = 0
            for p in range(N):
                si += cl[p] == ci
                sj += cl[p] == cj
            move = ci if si <= sj else cj  # the smaller cluster joins the larger
            for d in range(D):
                shift[d] = (x[j, d] - n[d] - x[i, d]) if move == ci else (
                    x[i, d] + n[d] - x[j, d])
            hidden = False
            if si + sj > 2:
                for a in range(N):
                    if cl[a] != ci or hidden:
                        continue
                    for b in range(N):
                        if cl[b] != cj or (a == i and b == j):
                            continue
                        sg = 1.0 if move == ci else -1.0
                        for d in range(D):
                            rel[d] = x[a, d] - x[b, d] + sg * shift[d]
                            w[d] = vel[a, d] - vel[b, d]
                        if _ray_meets(rel, w):
                            hidden = True
                            break
            if hidden:
                count[C_SHIELDED] += 1
                continue
            stay = cj if move == ci else ci
            for p in range(N):
                if cl[p] == move:
                    for d in range(D):
                        x[p, d] += shift[d]
                    cl[p] = stay
            merged = True
            code = TK.T_CAPTURE
            radius = 1.0
            vr2 = -vr
            count[C_CAPTURE] += 1
            on_bridged = deg[i] > 0 or deg[j] > 0
            if on_bridged:
                count[C_CAP_BRIDGED] += 1
            slot[i, j] = 1
            slot[j, i] = 1
            deg[i] += 1
            deg[j] += 1
            firstm[i, j] = _FIRST_BRIDGED if on_bridged else _FIRST_FREE
        dv = vr2 - vr
        _apply(ne, code, tnow, i, j, radius, n, dv, vel, kind, t, ii, jj, nrm, vib, vjb, via,
               vja, rad)
        ne += 1
        lastp[i] = j
        lastp[j] = i
        for p in (i, j):
            sp = 0.0
            for d in range(D):
                sp += vel[p, d] * vel[p, d]
            vmax = max(vmax, math.sqrt(sp))
        old = cl[i]
        if code == TK.T_RUPTURE:
            slot[i, j] = -1
            slot[j, i] = -1
            deg[i] -= 1
            deg[j] -= 1
            firstm[i, j] = _FIRST_NONE
            for p in range(N):  # is j still reached from i through the bridges?
                seen[p] = False
            seen[i] = True
            stack[0] = i
            top = 1
            while top > 0:
                top -= 1
                p = stack[top]
                for q in range(N):
                    if slot[p, q] >= 0 and not seen[q]:
                        seen[q] = True
                        stack[top] = q
                        top += 1
            if not seen[j]:  # the cluster splits: j's part gets a new label
                split = True
                lab = nextlab[0]
                nextlab[0] += 1
                for p in range(N):
                    if cl[p] == old and not seen[p]:
                        cl[p] = lab
        if merged or split:
            nm = _members(old, cl[j], cl, members)
            _renext_cluster(members, nm, x, vel, slot, cl, rcrit, tnow, tev, kev)
        else:
            for p in (i, j):
                for q in range(N):
                    if q != p and cl[q] == cl[p]:
                        dtq, kk = _pair_next(p, q, x, vel, slot[p, q] >= 0, rcrit)
                        a0 = min(p, q)
                        b0 = max(p, q)
                        tev[a0, b0] = tnow + dtq
                        tev[b0, a0] = tev[a0, b0]
                        kev[a0, b0] = kk
        if code == TK.T_CORE or code == TK.T_CAPTURE:
            nc += 1
            count[C_SINCE_KICK] += 1
            if kick_every > 0 and count[C_SINCE_KICK] >= kick_every:
                count[C_SINCE_KICK] = 0
                _kick(vel, K0, nk, ne - 1, kick_e, kick_f, kick_vm)
                nk += 1
                _renext_cluster(allp, N, x, vel, slot, cl, rcrit, tnow, tev, kev)
                vmax = _speed_max(vel)
    now[0] = tnow
    return ((kind[:ne], t[:ne], ii[:ne], jj[:ne], nrm[:ne], vib[:ne], vjb[:ne], via[:ne],
             vja[:ne], rad[:ne]), kick_e[:nk], kick_f[:nk], kick_vm[:nk])


def contact_rate(dim: int, n: int, density: float) -> float:
    """The process' contact rate per pair and unit relative speed, S n / N (S the
    cross-section: 2 sigma in 2-D, pi sigma^2 in 3-D; sigma = 1): pair (i, j) touches at the
    rate ``contact_rate * |v_i - v_j|``, so that the time is that of the gas at n sigma^D.
    """
    S = math.pi ** ((dim - 1) / 2) / math.gamma((dim + 1) / 2)
    return S * density / n


def check_clusters(clusters, shielding, bridged_captures) -> None:
    """Raise :class:`~wetgas.errors.ParameterError` unless ``clusters`` is 'tree' or
    'compact', and 'compact' comes with ``shielding`` and ``bridged_captures``."""
    if clusters not in ("tree", "compact"):
        raise ParameterError("clusters", clusters, "'tree' or 'compact'")
    if clusters == "compact" and not shielding:
        raise ParameterError("shielding", shielding,
                             "True with clusters='compact' (its geometry hides contacts)")
    if clusters == "compact" and not bridged_captures:
        raise ParameterError("bridged_captures", bridged_captures,
                             "True with clusters='compact'")


def check_parameters(dim, n, density, eloss, rcrit) -> None:
    """Raise :class:`~wetgas.errors.ParameterError` unless dim is 2 or 3, n >= 2,
    density > 0, eloss >= 0 and rcrit > 1 (the state parameters of every wet Kac run)."""
    if dim not in (2, 3):
        raise ParameterError("dim", dim, "2 or 3")
    check_range("n", n, 2)
    check_range("density", density, 0.0, lo_open=True)
    check_range("eloss", eloss, 0.0)
    check_range("rcrit", rcrit, 1.0, lo_open=True)


def kick_interval(n: int, thermostat: bool, kick_every: int | None) -> int:
    """Collisions between the thermostat's kicks: 0 without the thermostat, ``kick_every``
    if given (>= 1), else N // 4 (at least 1)."""
    if not thermostat:
        return 0
    if kick_every is None:
        return max(1, n // 4)
    check_range("kick_every", kick_every, 1)
    return int(kick_every)


def initial_velocities(dim: int, n: int, rng) -> np.ndarray:
    """Maxwell velocities, zero momentum, scaled to T = 2 K / (D (N - 1)) = 1 exactly."""
    vel = rng.normal(size=(n, dim))
    vel -= vel.mean(axis=0)
    return vel * math.sqrt(dim * (n - 1) / float(np.sum(vel * vel)))


@dataclass
class WetKacStretch:
    """One stretch of events generated by :meth:`WetKacProcess.generate`.

    Attributes
    ----------
    log : tuple
        ``(kind, time, i, j, normal, vi_before, vj_before, vi_after, vj_after, radius)``,
        arrays (M,) or (M, D), the form of :func:`wetgas.tangent._kernels.replay`: the two
        grains' velocities after every event (captures, cores, reflections and ruptures at
        r_crit, releases), the event's unit normal (i to j) and radius (1 or r_crit).
    kicks : tuple
        ``(after, f, vel_mid)``: the index of the event after which each kick came (M_k,),
        its factor (M_k,), the mean-free velocities before rescaling (M_k, N, D); after a
        kick every velocity is ``vel_mid * f``.
    collisions : int
        Collisions made: random contacts (captures and, with ``bridged_captures=False``,
        the dry contacts) + the bridges' cores.
    counts : ndarray (N_COUNTERS,)
        The increments of the counters ``C_*`` over the stretch.
    """

    log: tuple
    kicks: tuple
    collisions: int
    counts: np.ndarray


class WetKacProcess:
    """The wet Kac process run stretch by stretch (module docstring): its parameters, its
    state (:class:`WetKacState`, ``self.state``) and its random stream (``self.rng``, which
    drew the initial velocities; a caller that needs more random numbers, e.g. tangent
    vectors, takes them from it after construction).

    Parameters
    ----------
    dim, n, density, eloss, rcrit
        As :func:`kac_wet_lyapunov` (checked by :func:`check_parameters`).
    thermostat, kick_every
        The rescaling thermostat and its interval (:func:`kick_interval`).
    seed : int
    bridged_captures, binding, repeat_pairs, shielding : bool
        The model's switches (:func:`kac_wet_lyapunov`).
    clusters : {'tree', 'compact'}
        The clusters' geometry (:func:`kac_wet_lyapunov`, checked by
        :func:`check_clusters`).
    """

    def __init__(self, dim: int, n: int, density: float, eloss: float, rcrit: float, *,
                 thermostat: bool = True, kick_every: int | None = None, seed: int = 0,
                 bridged_captures: bool = True, binding: bool = True,
                 repeat_pairs: bool = True, shielding: bool = False, clusters: str = "tree"):
        check_parameters(dim, n, density, eloss, rcrit)
        check_clusters(clusters, shielding, bridged_captures)
        self.clusters = clusters
        self.kick_every = kick_interval(n, thermostat, kick_every)
        self.rng = np.random.default_rng(seed)
        self.state = WetKacState(initial_velocities(dim, n, self.rng))
        self.rate = contact_rate(dim, n, density)
        self._args = (float(rcrit), float(eloss), self.kick_every)
        self._switches = (bool(bridged_captures), bool(binding), bool(repeat_pairs),
                          bool(shielding))

    def generate(self, collisions: int) -> WetKacStretch:
        """Run until ``collisions`` more collisions (contacts + cores) or 8 * collisions
        + 64 events; the state moves on in place.  Raises ParameterError when the stretch
        made no collision (a process that stopped colliding)."""
        st = self.state
        c = int(collisions)
        cnt0 = st.count.copy()
        if self.clusters == "compact":
            log, ke, kf, kvm = _cluster_kernel(
                st.vel, st.now, st.x, st.cl, st.nextlab, st.slot, st.deg, st.firstm, st.count,
                st.lastp, c, 8 * c + 64, self.rate, *self._args, st.K0, self.rng,
                self._switches[1], self._switches[2])
        else:
            log, ke, kf, kvm = _wet_kernel(*st.arrays(), c, 8 * c + 64, self.rate,
                                           *self._args, st.K0, self.rng, *self._switches)
        d = st.count - cnt0
        made = int(d[C_CAPTURE] + d[C_CONTACT_DRY] + d[C_CORE])
        if made == 0:
            raise ParameterError("state", "no collisions in 8 * c + 64 events",
                                 "a process that keeps colliding")
        return WetKacStretch(log, (ke, kf, kvm), made, d)


def wet_kac_log(dim: int, n: int, density: float, eloss: float, rcrit: float, *,
                collisions: int, thermostat: bool = True, kick_every: int | None = None,
                seed: int = 0, bridged_captures: bool = True, binding: bool = True,
                repeat_pairs: bool = True, shielding: bool = False, clusters: str = "tree"):
    """Generate the wet Kac process' event log alone (no tangent vectors).

    Parameters
    ----------
    dim : {2, 3}
    n : int
        Grains (>= 2).
    density : float
        n sigma^D (sets the contact rate S n |v_i - v_j| / N).
    eloss : float
        E_loss >= 0 in units of the initial T (= 1).
    rcrit : float
        r_crit / sigma > 1.
    collisions : int
        Contacts + cores to generate.
    thermostat : bool
        Rescale every ``kick_every`` collisions (default N // 4, at least 1).
    kick_every : int, optional
    seed : int
    bridged_captures, binding, repeat_pairs, shielding : bool
        The model's switches (:func:`kac_wet_lyapunov`; the defaults: the plain model).
    clusters : {'tree', 'compact'}
        The clusters' geometry (:func:`kac_wet_lyapunov`).

    Returns
    -------
    log : tuple
        The ``log`` of a :class:`WetKacStretch`.
    kicks : tuple
        The ``kicks`` of a :class:`WetKacStretch`.
    state : WetKacState
        The state at the end (its ``count`` holds the counters ``C_*``).
    """
    check_range("collisions", collisions, 1)
    proc = WetKacProcess(dim, n, density, eloss, rcrit, thermostat=thermostat,
                         kick_every=kick_every, seed=seed, bridged_captures=bridged_captures,
                         binding=binding, repeat_pairs=repeat_pairs, shielding=shielding,
                         clusters=clusters)
    out = proc.generate(collisions)
    return out.log, out.kicks, proc.state


class _WetReplay(_Replay):
    """:class:`_Replay` with the thermostat's kicks (``self.kicks``: the index of the event
    each follows, the factors f and the velocities before rescaling) applied inside a
    segment."""

    kicks: tuple

    def _run(self, arrs, v, e0, e1):
        ke, kf, kvm = self.kicks
        N, D = self.N, self.D
        a = e0
        for q in range(int(np.searchsorted(ke, e0)), int(np.searchsorted(ke, e1))):
            b = int(ke[q]) + 1
            super()._run(arrs, v, a, b)
            TK.sync_all(arrs[1][b - 1], self.x, v, self.tl, self.T, self.none)
            Y = np.empty((self.T.shape[1], 2 * D * N))
            TK.from_matrix(self.T, N, D, Y)
            TK.to_matrix(kick_map(kvm[q], Y, kf[q]), N, D, self.T)
            v[:] = kvm[q] * kf[q]
            a = b
        super()._run(arrs, v, a, e1)


def _ratio_error(num, den):
    """Ratio of sums and the standard error of the block ratios."""
    per = num / np.maximum(den, 1)
    return float(num.sum() / max(den.sum(), 1)), float(per.std(ddof=1) / math.sqrt(len(per)))


def _binomial(k, n):
    p = k / n if n else float("nan")
    return p, (math.sqrt(p * (1.0 - p) / n) if n else float("nan"))


def kac_wet_lyapunov(dim: int, n: int, density: float, eloss: float, rcrit: float = 1.1, *,
                     collisions: int, transient: int | None = None, k: int | None = None,
                     thermostat: bool = True, kick_every: int | None = None,
                     qr_every: int | None = None, max_spread: float = MAX_SPREAD,
                     blocks: int = 10, seed: int = 0, bridged_captures: bool = True,
                     binding: bool = True, repeat_pairs: bool = True,
                     shielding: bool = False, clusters: str = "tree",
                     progress=None) -> KacWetResult:
    """Lyapunov exponents of the wet Kac process (module docstring).

    Parameters
    ----------
    dim : {2, 3}
    n : int
        Grains (>= 2).
    density : float
        n sigma^D.
    eloss : float
        E_loss / T >= 0 (T = 1 initially and, with the thermostat, at every kick).
    rcrit : float
        r_crit / sigma > 1.
    collisions : int
        Measured collisions, contacts + cores (>= blocks).
    transient : int, optional
        Collisions before measuring (default 20 N).
    k : int, optional
        Tangent vectors (default D N - D - 1).
    thermostat : bool
        The rescaling thermostat (needed for E_loss > 0 to keep T).
    kick_every : int, optional
        Collisions between kicks (default N // 4).
    qr_every : int, optional
        Events between QR decompositions (default: chosen in the transient, as in
        :func:`wetgas.analysis.kac_lyapunov.kac_lyapunov`).
    max_spread : float
        Precision a QR may lose (nats, 1..36).
    blocks : int
        Time blocks for the error bars.
    seed : int
    bridged_captures : bool
        False: a random contact of a grain that carries a bridge is an elastic core
        collision that forms no bridge (no captures on bridged grains).
    binding : bool
        False: a sub-threshold arrival at r_crit is released without loss instead of
        reflected (no bound cycles).
    repeat_pairs : bool
        False: a pair whose grains' last events were with each other (a pair that has
        just ruptured, say) gets no random contact until one of them has met another
        grain, as in a real gas (:func:`wetgas.analysis.kac_lyapunov.kac_lyapunov`).
    shielding : bool
        True: a random contact is rejected when a bridge partner of either grain hides it
        (the incoming grain's straight path back in time passes through the partner), so
        that a bridged pair presents the union of its grains' cross-sections, as in a real
        gas, not their sum (``shielded_fraction`` counts the rejections).
    clusters : {'tree', 'compact'}
        'tree' (default): every bridge carries its own relative position, so a cluster of
        three or more grains is a tree of independent pairs.  'compact' (needs
        ``shielding=True`` and ``bridged_captures=True``): grains carry positions, a
        cluster is a rigid joining of the clusters its random contacts meet, and all its
        pairs interact (docs/assumptions.md §4, "Compact clusters"); the shadow test
        covers every pair of the two clusters a contact would join.
    progress : callable, optional
        ``progress(info)`` at the start, after every re-orthonormalisation segment and at
        the end,
        ``info`` as :func:`wetgas.analysis.kac_lyapunov.progress_info` makes it
        (collisions: contacts + cores; the measured count's total is ``collisions``).

    Returns
    -------
    KacWetResult
    """
    check_parameters(dim, n, density, eloss, rcrit)
    check_clusters(clusters, shielding, bridged_captures)
    D, N = int(dim), int(n)
    k, transient = run_parameters(D, N, k=k, transient=transient, collisions=collisions,
                                  blocks=blocks, qr_every=qr_every, max_spread=max_spread,
                                  seed=seed)
    proc = WetKacProcess(D, N, density, eloss, rcrit, thermostat=thermostat,
                         kick_every=kick_every, seed=seed, bridged_captures=bridged_captures,
                         binding=binding, repeat_pairs=repeat_pairs, shielding=shielding,
                         clusters=clusters)
    st = proc.state
    rep = _WetReplay(N, D, k, proc.rng)
    every = 1 if qr_every is None else int(qr_every)
    worst_rate = 0.0
    edges = transient + np.linspace(0, collisions, blocks + 1).astype(np.int64)
    blog = np.zeros((blocks, k))
    btime = np.zeros(blocks)
    bcnt = np.zeros((blocks, N_COUNTERS), dtype=np.int64)
    bkick = np.zeros(blocks)
    worst, redone, done = 0.0, 0, 0
    total = transient + int(collisions)
    if progress is not None:
        progress(progress_info(0, transient, total))
    with _blas.limit(1):
        while done < total:
            meas = done >= transient
            b = int(np.searchsorted(edges, done, side="right")) - 1
            stop = int(edges[b + 1]) if meas else transient
            c = min(stop - done, 64 * every)
            v = st.vel.copy()
            now0 = float(st.now[0])
            stretch = proc.generate(c)
            arrs, kf = stretch.log, stretch.kicks[1]
            m = len(arrs[1])
            rep.kicks = stretch.kicks
            if progress is not None:  # collisions (contacts + cores) up to each event
                ncum = np.cumsum((arrs[0] == TK.T_CORE) | (arrs[0] == TK.T_CAPTURE))
            e0 = 0
            while e0 < m:
                e1 = min(m, e0 + every)
                t_end = arrs[1][e1 - 1]
                logrs, v, redone = rep.segment(arrs, v, e0, e1, t_end, max_spread, redone)
                spreads = [_spread(lr) for lr in logrs]
                worst = max(worst, *spreads)
                if not meas:
                    worst_rate = max(worst_rate, max(spreads) / (e1 - e0))
                else:
                    blog[b] += np.sum(logrs, axis=0)
                e0 = e1
                if progress is not None:
                    progress(progress_info(done + int(ncum[e1 - 1]), transient, total))
            if meas:
                btime[b] += st.now[0] - now0
                bcnt[b] += stretch.counts
                bkick[b] += k * float(np.sum(np.log(kf)))
            done += stretch.collisions
            if done >= transient and not meas and qr_every is None and worst_rate > 0.0:
                every = max(1, int(TARGET_FRACTION * max_spread / worst_rate))
    if progress is not None:
        progress(progress_info(total, transient, total, end=True))
    lam_mean = blog.sum(axis=0) / btime.sum()
    lam_err = (blog / btime[:, None]).std(axis=0, ddof=1) / math.sqrt(blocks)
    pos = blog[:, lam_mean > 0].sum(axis=1)
    cap = bcnt[:, C_CAPTURE] + bcnt[:, C_CONTACT_DRY]  # random contacts
    coll = cap + bcnt[:, C_CORE]
    h_enc, h_enc_err = _ratio_error(pos, 2 * cap)
    h_all, h_all_err = _ratio_error(pos, 2 * coll)
    tot = bcnt.sum(axis=0)
    fb, fb_err = _binomial(int(tot[C_ALL_BOUND]), int(tot[C_ALL_FIRST]))
    ff, ff_err = _binomial(int(tot[C_FREE_BOUND]), int(tot[C_FREE_FIRST]))
    ncap = max(int(tot[C_CAPTURE]), 1)
    return KacWetResult(
        exponents=lam_mean, exponent_errors=lam_err, h_enc=h_enc, h_enc_error=h_enc_err,
        h_all=h_all, h_all_error=h_all_err,
        kick_term=float(bkick.sum() / max(2 * int(cap.sum()), 1)),
        bound_fraction=fb, bound_fraction_error=fb_err,
        bound_fraction_free=ff, bound_fraction_free_error=ff_err,
        bridged_capture_fraction=float(tot[C_CAP_BRIDGED]) / ncap,
        dry_contact_fraction=float(tot[C_CONTACT_DRY]) / max(int(cap.sum()), 1),
        cores_per_capture=float(tot[C_CORE]) / ncap,
        ruptures_per_capture=float(tot[C_RUPTURE]) / ncap,
        releases_per_capture=float(tot[C_RELEASE]) / ncap,
        shielded_fraction=float(tot[C_SHIELDED]) / max(int(cap.sum() + tot[C_SHIELDED]), 1),
        bridged_captures=bool(bridged_captures), binding=bool(binding),
        shielding=bool(shielding), clusters=str(clusters), dim=D, n=N,
        density=float(density), eloss=float(eloss),
        rcrit=float(rcrit),
        thermostat=bool(thermostat), collisions=int(collisions), captures=int(tot[C_CAPTURE]),
        time=float(btime.sum()), qr_every=every, worst_spread=worst, redone=redone,
        blocks=int(blocks))
