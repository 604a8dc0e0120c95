"""tangent.geometry on constructed subspaces with known angles, and on free flight."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wetgas.errors import ParameterError
from wetgas.tangent.geometry import (
    block_z,
    log_volume_in_velocity_space,
    principal_angles,
    time_since_last_event,
)


def subspace(Zq, n, dim, rng=None):
    """Rows spanning {(Z dp, dp)} for an (ND, ND) Z, mixed by a random invertible map."""
    m = n * dim
    Y = np.concatenate([Zq, np.eye(m)], axis=0).T  # (m, 2m): rows are the vectors
    if rng is not None:
        Y = rng.normal(size=(m, m)) @ Y
    return Y


@pytest.mark.parametrize("dim", [2, 3])
def test_free_flight_turns_velocity_space_into_z_equal_t(dim):
    """Velocity space after a free flight t: dq = t dp, angles atan(t), Z = t I exactly."""
    n, t = 5, 2.5
    rng = np.random.default_rng(1)
    Y = subspace(t * np.eye(n * dim), n, dim, rng)
    np.testing.assert_allclose(principal_angles(Y, n, dim), math.atan(t), atol=1e-12)
    assert log_volume_in_velocity_space(Y, n, dim) == pytest.approx(
        n * dim * math.log(math.cos(math.atan(t))), rel=1e-12)
    bz = block_z(Y, n, dim)
    np.testing.assert_allclose(bz["Z"], np.broadcast_to(t * np.eye(dim), (n, dim, dim)),
                               atol=1e-12)
    assert bz["residual"] < 1e-24


def test_per_grain_times_and_the_velocity_split():
    """Z_i = tau_i along, 2 tau_i across the velocity: recovered grain by grain."""
    n, dim = 4, 3
    rng = np.random.default_rng(2)
    tau = rng.uniform(0.5, 5.0, n)
    v = rng.normal(size=(n, dim))
    vh = v / np.linalg.norm(v, axis=1, keepdims=True)
    Zb = [t * np.outer(u, u) + 2 * t * (np.eye(dim) - np.outer(u, u)) for t, u in zip(tau, vh,
                                                                                       strict=True)]
    Zq = np.zeros((n * dim, n * dim))
    for i, Z in enumerate(Zb):
        Zq[i * dim:(i + 1) * dim, i * dim:(i + 1) * dim] = Z
    bz = block_z(subspace(Zq, n, dim, rng), n, dim, v)
    np.testing.assert_allclose(bz["z_parallel"], tau, rtol=1e-10)
    np.testing.assert_allclose(bz["z_transverse"], 2 * tau, rtol=1e-10)
    np.testing.assert_allclose(bz["z_mean"], (tau + 2 * 2 * tau) / 3, rtol=1e-10)


def test_known_principal_angles_and_a_coupled_z():
    """Vectors (sin a_j e_j, cos a_j e_j): angles a_j; off-diagonal Z leaves a residual."""
    n, dim = 3, 2
    a = np.array([0.1, 0.4, 0.7, 1.0, 1.3, 1.5])
    Y = np.zeros((6, 12))
    for j in range(6):
        Y[j, j], Y[j, 6 + j] = math.sin(a[j]), math.cos(a[j])
    rng = np.random.default_rng(3)
    Y = rng.normal(size=(6, 6)) @ Y
    np.testing.assert_allclose(principal_angles(Y, n, dim), a, atol=1e-12)
    assert log_volume_in_velocity_space(Y, n, dim) == pytest.approx(np.sum(np.log(np.cos(a))))
    Zq = np.eye(6)
    Zq[0, 5] = Zq[5, 0] = 3.0  # grain 0's dq depends on grain 2's dp: not block-diagonal
    assert block_z(subspace(Zq, n, dim), n, dim)["residual"] > 0.1


def test_a_subspace_of_lower_dimension_is_basis_independent():
    n, dim = 6, 2
    rng = np.random.default_rng(4)
    Y = rng.normal(size=(8, 24))
    R = rng.normal(size=(8, 8))
    np.testing.assert_allclose(principal_angles(Y, n, dim), principal_angles(R @ Y, n, dim),
                               atol=1e-10)
    np.testing.assert_allclose(block_z(Y, n, dim)["Z"], block_z(R @ Y, n, dim)["Z"],
                               atol=1e-9)


def test_time_since_last_event():
    last = np.full(3, -np.inf)
    log = {"time": np.array([1.0, 2.0]), "i": np.array([0, 1]), "j": np.array([1, 0])}
    np.testing.assert_array_equal(time_since_last_event(log, 3.0, last), [1.0, 1.0, np.inf])
    with pytest.raises(ParameterError):
        time_since_last_event(log, 3.0)


def test_bad_input():
    with pytest.raises(ParameterError, match="vectors"):
        principal_angles(np.zeros((2, 10)), 3, 2)  # wrong length
    with pytest.raises(ParameterError, match="vectors"):
        principal_angles(np.ones((2, 12)), 3, 2)   # dependent
    with pytest.raises(ParameterError, match="vectors"):
        block_z(np.eye(12)[:1], 3, 2)              # k < D
