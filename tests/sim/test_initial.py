"""Initial states: reach in packing fraction, no overlaps, exact T0, zero momentum, errors."""

import numpy as np
import pytest

from wetgas.errors import ParameterError
from wetgas.sim.initial import box_length, maxwell_velocities, random_state
from wetgas.sim.state import validate_state


@pytest.mark.parametrize(("dim", "n", "phi"), [(3, 250, 0.5), (3, 100, 0.05), (2, 200, 0.6),
                                               (2, 37, 0.3), (3, 2000, 0.5)])
def test_random_state_reaches_phi_without_overlap(dim, n, phi):
    s = random_state(dim, n, phi, temperature=1.7, seed=11, melt=5)
    assert s.packing_fraction == pytest.approx(phi, rel=1e-12)
    assert validate_state(s, tol=1e-12)["max_overlap"] <= 1e-12
    assert s.temperature() == pytest.approx(1.7, rel=1e-13)
    assert np.abs(s.momentum()).max() < 1e-11


def test_melting_leaves_the_lattice():
    s0 = random_state(3, 512, 0.3, seed=1, melt=0)
    s1 = random_state(3, 512, 0.3, seed=1, melt=20)
    d = s1.pos - s0.pos
    d -= s1.box * np.round(d / s1.box)
    a = s1.box[0] / 8  # simple cubic cell edge
    assert np.median(np.linalg.norm(d, axis=1)) > 0.5 * a
    # orientational memory gone: the lattice's (100) Bragg peak is down to noise
    q = 2 * np.pi / a
    s_q = [abs(np.exp(1j * q * s.pos[:, k]).sum()) ** 2 / s.n for s in (s0, s1) for k in (0,)]
    assert s_q[0] > 50 and s_q[1] < 10


def test_same_seed_same_state_and_rng_continues():
    a = random_state(2, 50, 0.2, seed=3)
    b = random_state(2, 50, 0.2, seed=3)
    assert a.equal(b)
    assert not a.equal(random_state(2, 50, 0.2, seed=4))


def test_maxwell_velocities_are_maxwellian():
    v = maxwell_velocities(20000, 3, 2.0, np.random.default_rng(0))
    # kurtosis of one component of a Gaussian is 3; the variance is T exactly
    x = v[:, 0]
    assert np.mean(x**4) / np.mean(x**2) ** 2 == pytest.approx(3.0, abs=0.1)
    assert np.sum(v**2) / (3 * (20000 - 1)) == pytest.approx(2.0, rel=1e-13)


@pytest.mark.parametrize(("args", "name"), [
    ((3, 100, 0.55), "phi"), ((2, 100, 0.65), "phi"), ((3, 1, 0.1), "n"),
    ((3, 4, 0.3), "n"), ((3, 100, 0.0), "phi"), ((4, 100, 0.1), "dim"),
])
def test_errors_name_the_parameter(args, name):
    with pytest.raises(ParameterError) as e:
        random_state(*args)
    assert e.value.name == name


def test_box_too_small_for_rcrit():
    assert box_length(3, 64, 0.2) < 2 * 3.0
    with pytest.raises(ParameterError, match="r_crit"):
        random_state(3, 64, 0.2, rcrit=3.0)
