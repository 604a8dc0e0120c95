"""The shipped KSE map files: valid, and the grids issue 9 asks for."""

import numpy as np
import pytest

from wetgas.reproduce import MAPS, sweep_file
from wetgas.sweep import load_sweep


def coords(spec):
    return {k: v for d in spec.dims for k, v in d.coords.items()}


@pytest.mark.parametrize("name", [n for names in MAPS.values() for n in names])
def test_every_map_file_is_a_valid_lyapunov_sweep_with_a_dry_reference(name):
    spec = load_sweep(sweep_file(name))
    assert spec.command == "lyapunov"
    c = coords(spec)
    dims = [d.name for d in spec.dims]
    assert {"rcrit", "eloss_over_t", "density", "seed"} <= set(dims)  # what fit_map reads
    assert c["eloss_over_t"][0] == 0.0 and c["model"][0] == "dry"
    assert set(c["model"][1:]) == {"minimal"}
    dens = np.array(c["density"])
    assert len(dens) >= 3 and np.all(np.diff(dens) > 0)
    for task in spec.tasks.values():
        assert task.config["n"] >= 36 and task.config["lyapunov"]["k"] == (
            task.config["dim"] * task.config["n"])


def test_the_2d_map_is_the_grid_of_issue_9():
    spec = load_sweep(sweep_file("kse_map_2d"))
    c = coords(spec)
    task = next(iter(spec.tasks.values())).config
    assert task["dim"] == 2 and task["n"] >= 100
    assert c["rcrit"] == [1.05, 1.1, 1.2]
    assert c["eloss_over_t"] == [0.0, 0.01, 0.03, 0.1, 0.3]
    dens = np.array(c["density"])
    assert len(dens) >= 6 and dens[0] == 1e-3 and dens[-1] == 0.1
    assert np.allclose(np.diff(np.log(dens)), np.log(100) / (len(dens) - 1), rtol=2e-3)
    assert len(c["seed"]) >= 3
    # the dry reference runs once per density and seed, shared by every r_crit
    assert len(spec.tasks) == len(spec.point_hash) - 2 * len(dens) * len(c["seed"])
    three = load_sweep(sweep_file("kse_map_3d"))
    assert next(iter(three.tasks.values())).config["dim"] == 3
    c3 = coords(three)
    assert c3["rcrit"] == [1.05, 1.1, 1.2]       # the r_crit range of issue 16
    assert c3["eloss_over_t"][0] == 0.0 and c3["eloss_over_t"][-1] == 0.3
    assert len(c3["density"]) >= 5 and len(c3["seed"]) >= 3
    assert len(three.tasks) < len(spec.tasks)
