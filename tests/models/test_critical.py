"""Tests of wetgas.models.critical: v_crit / b_crit against the paper's closed forms,
the paper's quartic discriminant, and direct integration of the relative motion."""

import numpy as np
import pytest

from wetgas.errors import ParameterError
from wetgas.models.bridge import extended, minimal, square_well
from wetgas.models.critical import b_crit, b_crit_extended_paper, v_crit
from wetgas.models.integrate import integrate_impact


def paper_discriminant(b, v, gamma):
    """The paper's printed discriminant (Sec. 'Determination of the Critical Velocity')."""
    return (16 * v**4 * b**4
            + (8 * v**6 - 4 * v**4 * (5 * gamma + 9) + v**2 * (27 + 18 * gamma - gamma**2))
            * b**2
            - v**6 + v**8 + 3 * v**6 * gamma + 3 * v**4 * (gamma - 1) * gamma
            + v**2 * (gamma - 3) * gamma**2 - gamma**3)


@pytest.mark.parametrize("model", [minimal(1.1), minimal(1.5), square_well(1.5)])
def test_numeric_v_crit_matches_mcmkrit(model):
    b = np.linspace(0.0, 1.0, 21)
    closed = 1.0 / np.sqrt(1.0 - b * b / model.r_crit**2)  # Eq. (MCMkrit)
    assert np.allclose(v_crit(model, b, method="numeric"), closed, rtol=1e-12, atol=0)


@pytest.mark.parametrize("rc", [1.1, 1.5, 2.0])
def test_extended_b_crit_numeric_matches_ecmkrit(rc):
    model = extended(rc)
    w = np.linspace(1.001, float(v_crit(model, 1.0)) * 0.999, 15)
    assert np.allclose(b_crit(model, w, method="numeric"), b_crit_extended_paper(w, rc),
                       rtol=0, atol=1e-12)


@pytest.mark.parametrize("model", [minimal(1.5), extended(1.5), extended(1.1)])
def test_b_crit_inverts_v_crit(model):
    b = np.linspace(0.05, 0.95, 10)
    assert np.allclose(b_crit(model, v_crit(model, b)), b, rtol=0, atol=1e-11)


@pytest.mark.parametrize("rc", [1.2, 1.5, 2.0, 3.0])
def test_paper_discriminant_vanishes_with_b_in_units_of_rc_minus_sigma(rc):
    """The printed polynomial vanishes on the critical line iff b is measured in units of
    r_crit - sigma (and v in v_loss); in units of sigma it does not (except r_crit = 2)."""
    model = extended(rc)
    gamma = (2 * rc - 1) / (rc - 1) ** 2
    b = np.linspace(0.1, 0.9, 9)
    w = v_crit(model, b)
    on_line = paper_discriminant(b / (rc - 1), w, gamma)
    scale = paper_discriminant(b / (rc - 1), 1.2 * w, gamma)  # off the line: O(1) values
    assert np.all(np.abs(on_line) < 1e-10 * np.abs(scale).max())
    assert np.all(np.abs(scale) > 1e-6)
    if rc != 2.0:
        assert np.all(np.abs(paper_discriminant(b, w, gamma)) > 1e-3)


@pytest.mark.parametrize("model", [minimal(1.5), extended(1.5), square_well(1.3)])
def test_b_crit_separates_bound_and_scattered_in_direct_integration(model):
    for w in (1.05, 1.3):
        bc = float(b_crit(model, w))
        if bc >= 1.0:
            continue
        lo = integrate_impact(model, bc * (1 - 1e-4), w, 2.0)
        hi = integrate_impact(model, min(bc * (1 + 1e-4), 0.999), w, 2.0)
        assert lo.outcome == "scattered"
        assert hi.outcome == "bound"


def test_head_on_and_slow_limits():
    for model in (minimal(1.5), extended(1.5)):
        assert v_crit(model, 0.0, method="numeric") == pytest.approx(1.0, abs=1e-12)
        assert b_crit(model, 0.9) == 0.0
        assert b_crit(model, np.inf) == 1.0


def test_invalid_input():
    with pytest.raises(ParameterError):
        v_crit(minimal(1.5), 1.5)
    with pytest.raises(ParameterError):
        b_crit(minimal(1.5), -1.0)
