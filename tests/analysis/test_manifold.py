"""analysis.manifold: E^u along a short dry tangent run, and the per-collision bookkeeping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wetgas.analysis.manifold import AFTER_BOUND, WET_CLASSES, measure_manifold, paper_log_det
from wetgas.errors import ParameterError


def test_paper_log_det_dry_disks_closed_form():
    b = np.array([0.0, 0.3, 0.9])
    x = np.array([5.0, 20.0, 1.0])
    c = np.sqrt(1 - b * b)
    np.testing.assert_allclose(paper_log_det(b, x, 2), np.log(np.abs(1 - 2 * (x + c) / c)),
                               rtol=1e-13)


def test_increments_add_up_to_the_ks_entropy(warm_engine):
    """sum of velocity-space increments = sum of ln|R_ii| + a bounded boundary term."""
    r = measure_manifold(2, 9, 0.03, transient=450, collisions=1200, per_collision=True,
                         blocks=4, seed=3)
    inc = r["increments"]
    assert inc["collisions"] > 1100
    # 2 h/(N nu) per collision; the projected log volume changes by O(k) over the run
    bound = 0.05  # measured: 0.004 (ln-volume change of about 5 over 1200 collisions)
    assert abs(inc["mean_measured"] - 2 * r["h_per_collision"]) < bound
    assert r["k_positive"] == r["k"] == 15
    assert 0 < r["min_cos"] < 1  # E^u is a graph over velocity space, far from it
    zt = r["z_transverse_vs_tau"]
    assert zt["slope"] > 0.5 and zt["corr"] > 0.5
    # the measured Z explains part of the gap left by the logged x_i
    assert inc["mean_gap_z"] < inc["mean_gap"]
    assert math.isfinite(inc["mean_gap_error"])


def test_bad_input():
    with pytest.raises(ParameterError, match="density"):
        measure_manifold(2, 9, 0.0)
    with pytest.raises(ParameterError, match="eloss"):
        measure_manifold(2, 9, 0.03, eloss=0.1)


def test_wet_increments_by_class_partition_the_growth(warm_engine):
    r = measure_manifold(2, 16, 0.05, model="minimal", eloss=0.3, rcrit=1.1,
                         thermostat="rescale", transient=400, collisions=900,
                         per_collision=True, blocks=4, seed=2)
    c = r["increments_by_class"]
    assert abs(c["mean_measured"] - 2 * r["h_per_collision"]) < 0.05
    parts = [c[k] for k in WET_CLASSES]  # AFTER_BOUND is a subset of the free captures
    shares = sum(p["share_of_growth"] for p in parts)
    fractions = sum(p["fraction"] for p in parts)
    assert c[AFTER_BOUND]["count"] <= (c["capture_free_scatter"]["count"]
                                       + c["capture_free_bound"]["count"])
    # disjoint classes; only captures whose cycle is still open at the end are in none
    assert 0.97 < fractions <= 1.0 + 1e-12
    assert 0.9 < shares < 1.1
    assert c["core_in_bridge"]["count"] > 0 and c["capture_free_scatter"]["count"] > 0
