"""The chaos of an isolated bound cluster of the square well.

Where does the wet gas's excess KS entropy come from?  An isolated bound *pair* is
integrable: its relative motion is a billiard in the annulus sigma < r < r_crit, whose
angular momentum is conserved, so its exponents fall to 0 as 1/t.  An isolated bound
cluster of three or more grains is not.  This module builds such clusters and measures
their KS entropy per core collision, g_s, with the package's own tangent-space replay
(``wetgas.tangent``): the number a cluster contributes for every core collision it makes,
to be compared with what the gas's clusters carry (docs/assumptions.md).

The square well is scale-free while a cluster stays bound: its reflections at r_crit are
elastic whatever the speed, so g_s (per collision) depends only on D, s, r_crit and the
cluster's shape in phase space -- its angular momentum relative to its energy, which the
dynamics conserves -- and not on the speed.  ``eloss`` is set far above the cluster's
kinetic energy, so nothing ruptures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wetgas.errors import ParameterError, check_dimension
from wetgas.sim.engine import Simulation
from wetgas.sim.state import SimState

#: side of the (periodic) box the cluster floats in; far larger than any cluster
BOX = 50.0


@dataclass(frozen=True)
class ClusterEntropy:
    """KS entropy per core collision of isolated bound clusters (one run per seed).

    ``g`` is h_KS t / C: the sum of the positive exponents times the run's time over its
    core collisions (nats per core collision); ``lam`` the same for the largest exponent.
    ``g_seed``/``g_seed_error``: per seed (block error of that run); ``g``/``g_error``:
    the mean over seeds and its standard error (the seeds differ in shape and angular
    momentum, so their scatter is the physics' as much as the noise's).
    ``failed_seeds``: (seed, message) of runs the tangent replay's precision guard
    stopped (a core collision that spread the vectors beyond double precision); they
    are left out of the means, and said so.
    """

    dim: int
    size: int
    rcrit: float
    rotation: str
    collisions: int
    seeds: tuple
    g: float
    g_error: float
    lam: float
    lam_error: float
    g_seed: tuple
    g_seed_error: tuple
    lam_seed: tuple
    bonds_seed: tuple
    failed_seeds: tuple = ()


def bound_cluster_state(dim: int, size: int, rcrit: float, seed: int = 0,
                        rotation: str = "thermal") -> SimState:
    """An isolated cluster of ``size`` grains, every pair nearer than r_crit bridged.

    Grains are placed one after the other at distance (1 + r_crit)/2 from a randomly
    chosen earlier grain, in a random direction, rejecting hard-core overlaps (a random
    compact cluster); velocities are Maxwellian with the total momentum removed and unit
    mean squared speed.  ``rotation='zero'`` also removes the rigid rotation (zero
    angular momentum about the centre of mass); ``'thermal'`` keeps the angular momentum
    the Maxwellian draw gives.  A bound pair whose impact parameter exceeds sigma would
    circle without ever colliding; :func:`cluster_entropy` redraws such states.
    """
    check_dimension(dim)
    if isinstance(size, bool) or int(size) != size or not 2 <= size <= 64:
        raise ParameterError("size", size, "an integer in [2, 64]")
    if not 1.0 < float(rcrit) <= 2.0:
        raise ParameterError("rcrit", rcrit, "(1, 2]")
    if rotation not in ("thermal", "zero"):
        raise ParameterError("rotation", rotation, "'thermal' or 'zero'")
    rng = np.random.default_rng(seed)
    d = 0.5 * (1.0 + rcrit)
    pos = [np.zeros(dim)]
    while len(pos) < size:
        u = rng.normal(size=dim)
        p = pos[rng.integers(len(pos))] + d * u / np.linalg.norm(u)
        if all(np.linalg.norm(p - q) >= 1.0 + 1e-9 for q in pos):
            pos.append(p)
    pos = np.array(pos)
    pos += BOX / 2 - pos.mean(0)
    vel = rng.normal(size=(size, dim))
    vel -= vel.mean(0)
    if rotation == "zero":
        c = pos - pos.mean(0)
        if dim == 2:
            omega = (c[:, 0] * vel[:, 1] - c[:, 1] * vel[:, 0]).sum() / (c ** 2).sum()
            vel -= omega * np.stack([-c[:, 1], c[:, 0]], 1)
        else:
            inertia = sum(ci @ ci * np.eye(3) - np.outer(ci, ci) for ci in c)
            omega = np.linalg.lstsq(inertia, np.cross(c, vel).sum(0), rcond=None)[0]
            vel -= np.cross(omega, c)
    vel /= np.sqrt((vel ** 2).sum(1).mean())
    bonds = np.array([[i, j] for i in range(size) for j in range(i + 1, size)
                      if np.linalg.norm(pos[i] - pos[j]) < rcrit], dtype=np.int64)
    return SimState(dim=dim, box=np.full(dim, BOX), pos=pos, vel=vel,
                    bonds=bonds.reshape(-1, 2), bond_step=np.zeros(len(bonds), np.int64),
                    bond_pending=np.zeros(len(bonds), bool))


def _eloss(state: SimState) -> float:
    # far above the cluster's kinetic energy: no arrival at r_crit can rupture a bridge
    return 1e6 * 0.5 * float((state.vel ** 2).sum())


def _collides(state: SimState, rcrit: float) -> bool:
    """True if the cluster makes core collisions (a pair may circle without any)."""
    sim = Simulation(state.copy(), model="squarewell", eloss=_eloss(state), rcrit=rcrit)
    sim.run(collisions=20, time=1000.0)   # ~10^4 crossings of the well at unit speed
    return sim.counters()["collisions"] >= 20


def cluster_entropy(dim: int, size: int, rcrit: float, seeds=(1, 2, 3),
                    collisions: int = 20000, rotation: str = "thermal",
                    blocks: int = 5) -> ClusterEntropy:
    """KS entropy per core collision, g_s, of isolated bound clusters (one per seed).

    Each seed's cluster (:func:`bound_cluster_state`; redrawn with the next draws of the
    same seed while it makes no core collisions) runs ``collisions`` core collisions of
    the full tangent-space replay (the square well, nothing ruptures, no thermostat).
    """
    from wetgas.tangent.spectrum import lyapunov_spectrum

    if isinstance(collisions, bool) or int(collisions) != collisions or collisions < 100:
        raise ParameterError("collisions", collisions, "an integer >= 100")
    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ParameterError("seeds", seeds, "at least one seed")
    g, ge, lam, bonds, failed = [], [], [], [], []
    for seed in seeds:
        for attempt in range(100):
            st = bound_cluster_state(dim, size, rcrit, seed=[seed, attempt], rotation=rotation)
            if _collides(st, rcrit):
                break
        else:
            raise ParameterError("rotation", rotation,
                                 f"a state that collides (seed {seed}: none in 100 draws)")
        # k = D s vectors: the expanding half and the zero modes, all h_KS needs; the
        # contracting half would widen the spread a near-grazing core collision opens
        try:
            r = lyapunov_spectrum(st, model="squarewell", eloss=_eloss(st), rcrit=rcrit,
                                  collisions=int(collisions), blocks=blocks, k=dim * size)
        except ParameterError as err:
            if err.name != "max_spread":
                raise
            failed.append((seed, str(err)))
            continue
        if r.counts["rupture"]:
            raise RuntimeError("a bridge of the isolated cluster ruptured")  # cannot happen
        ex = np.asarray(r.exponents)
        per = r.time / r.collisions
        g.append(r.ks_entropy * per)
        ge.append(r.ks_error * per)
        lam.append(ex[0] * per)
        bonds.append(len(st.bonds))
    if not g:
        raise RuntimeError(f"every seed failed the precision guard: {failed}")
    g_arr, lam_arr = np.array(g), np.array(lam)
    sem = (lambda a: float(a.std(ddof=1) / np.sqrt(len(a))) if len(a) > 1 else float("nan"))
    return ClusterEntropy(dim=dim, size=size, rcrit=float(rcrit), rotation=rotation,
                          collisions=int(collisions), seeds=seeds, g=float(g_arr.mean()),
                          g_error=sem(g_arr), lam=float(lam_arr.mean()), lam_error=sem(lam_arr),
                          g_seed=tuple(g), g_seed_error=tuple(ge), lam_seed=tuple(lam),
                          bonds_seed=tuple(bonds), failed_seeds=tuple(failed))
