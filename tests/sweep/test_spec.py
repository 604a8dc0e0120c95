"""Sweep files: expansion into tasks, seeds, derived keys, and every bad input named."""

import numpy as np
import pytest

from wetgas.runs.config import RunConfig
from wetgas.sweep.spec import SweepError, parse_sweep

BASE = """
command = "simulate"
[base]
dim = 2
n = 20
model = "minimal"
rcrit = 1.1
eloss = 0.1
temperature = 2.0
collisions = 100
"""
DRYLESS = BASE.replace("eloss = 0.1\n", "")


def sweep(body: str, base: str = BASE) -> str:
    return base + "[sweep]\n" + body


def test_cartesian_grid_zip_and_seeds_expand_in_order():
    spec = parse_sweep(sweep('grid = { density = [0.01, 0.02, 0.04] }\n'
                             'zip = { eloss = [0.1, 0.2], restitution = [1.0, 0.9] }\n'
                             'seeds = [7, 8]\n', base=DRYLESS))
    assert [d.name for d in spec.dims] == ["density", "eloss", "seed"]
    assert spec.shape == (3, 2, 2) and len(spec.point_hash) == 12 == len(spec.tasks)
    assert spec.dims[1].coords == {"eloss": [0.1, 0.2], "restitution": [1.0, 0.9]}
    # C order: the last point is the last value of every dimension
    last = spec.tasks[spec.point_hash[-1]].config
    assert (last["density"], last["eloss"], last["restitution"], last["seed"]) == \
        (0.04, 0.2, 0.9, 8)
    # every task is the run configuration the command validates, with the same hash
    for h, task in spec.tasks.items():
        assert RunConfig.from_dict(task.config).config_hash() == h


def test_derived_eloss_over_t_and_points_sharing_a_task():
    spec = parse_sweep(sweep('grid = { rcrit = [1.05, 1.1] }\n'
                             'zip = { eloss_over_t = [0.0, 0.03], model = ["dry", "minimal"] '
                             '}\n', base=DRYLESS.replace('model = "minimal"\n', "")
                             .replace("rcrit = 1.1\n", "") + "density = 0.01\nseed = 3\n"))
    assert spec.shape == (2, 2, 1)
    configs = [spec.tasks[h].config for h in spec.point_hash]
    assert configs[1]["eloss"] == 0.03 * 2.0  # eloss = eloss_over_t * temperature
    # the dry gas ignores rcrit: its two grid points are one task
    assert spec.point_hash[0] == spec.point_hash[2]
    assert len(spec.tasks) == 3
    assert len(spec.tasks[spec.point_hash[0]].points) == 2


def test_seed_count_is_drawn_from_the_root_seed_alone():
    a = parse_sweep(sweep("grid = { density = [0.01, 0.02] }\nseeds = 4\n"))
    b = parse_sweep(sweep("grid = { density = [0.02, 0.01] }\nseeds = 6\n"))
    c = parse_sweep(sweep("grid = { density = [0.01] }\nseeds = 4\nroot_seed = 1\n"))
    sa, sb, sc = (s.dims[-1].coords["seed"] for s in (a, b, c))
    expect = [int(s.generate_state(1, np.uint32)[0])
              for s in np.random.SeedSequence(0).spawn(6)]
    assert sb == expect and sa == expect[:4]  # the i-th seed never depends on the rest
    assert len(set(sc) & set(sa)) == 0


def test_hash_ignores_spelling_and_key_order_but_not_content():
    a = parse_sweep(sweep("grid = { density = [0.01, 0.02] }\nseeds = [1, 2]\n"))
    respelt = BASE.replace("temperature = 2.0", "temperature = 2")
    b = parse_sweep("# another spelling\n" + sweep(
        "seeds = [1, 2]\ngrid = {density=[1e-2, 2e-2]}\n", base=respelt))
    c = parse_sweep(sweep("grid = { density = [0.01, 0.02] }\nseeds = [1, 3]\n"))
    assert a.hash == b.hash and a.hash != c.hash


@pytest.mark.parametrize("text, name, words", [
    (sweep("grid = { density = [0.01] }\nseed = [1]\n"), "sweep.seed", "no such key"),
    (sweep("grid = { density = [0.01] }\nseeds = [1]\n") + "[extra]\nx = 1\n", "extra",
     "no such key"),
    (sweep("grid = { densty = [0.01] }\nseeds = [1]\n"), "sweep.grid.densty", "run key"),
    (sweep('grid = { "output.dir" = ["a", "b"] }\nseeds = [1]\n'), "sweep.grid.output.dir",
     "store"),
    (sweep("grid = { density = [] }\nseeds = [1]\n"), "sweep.grid.density", "non-empty"),
    (sweep("grid = {}\n", base=BASE + "density = 0.01\nseed = 1\n"), "sweep", "empty grid"),
    (sweep("grid = { density = [0.01, 0.01] }\nseeds = [1]\n"), "sweep.grid.density",
     "distinct"),
    (sweep("grid = { seed = [1, 2] }\n", base=BASE + "density = 0.01\n"), "sweep.grid.seed",
     "seeds"),
    (sweep("grid = { density = [0.01] }\nseeds = [1]\n", base=BASE + "seed = 4\n"),
     "base.seed", "seeds sets it"),
    (sweep("grid = { density = [0.01], eloss_over_t = [0.1] }\nseeds = [1]\n"),
     "base.eloss", "sets eloss_over_t"),
    (sweep("grid = { density = [0.01] }\nseeds = [1]\n", base=BASE + "phi = 0.01\n"),
     "sweep.grid.density", "one of phi and density"),
    (sweep("zip = { density = [0.01, 0.02], eloss = [0.1] }\nseeds = [1]\n", base=DRYLESS),
     "sweep.zip", "equal length"),
    (sweep("grid = { density = [0.01] }\nseeds = 0\n"), "sweep.seeds", ">= 1"),
    (sweep("grid = { density = [0.01] }\nseeds = [1, 2]\nroot_seed = 3\n"), "sweep.root_seed",
     "integer seeds"),
    (sweep("grid = { density = [0.01] }\nseeds = [1]\n").replace('"simulate"', '"simulat"'),
     "command", "lyapunov"),
    ("command = 'simulate'\n[base\n", "toml", "valid TOML"),
])
def test_bad_sweep_files_are_named(text, name, words):
    with pytest.raises(SweepError) as err:
        parse_sweep(text)
    assert err.value.name == name, str(err.value)
    assert words in str(err.value)


def test_a_value_out_of_range_names_its_grid_point():
    text = sweep("grid = { density = [0.01, 0.9], restitution = [1.0, 0.5] }\nseeds = [1]\n")
    with pytest.raises(SweepError) as err:
        parse_sweep(text)
    msg = str(err.value)
    assert err.value.name == "density" and "density = 0.9" in err.value.point
    assert "restitution = 1.0" in msg and "and 1 more grid points fail" in msg
    # a mistake in [base] shows at every point alike: it is named as the base's
    with pytest.raises(SweepError) as err:
        parse_sweep(sweep("grid = { density = [0.01, 0.02] }\nseeds = [1]\n",
                          base=BASE.replace("n = 20", "n = 1")))
    assert err.value.name == "base.n" and err.value.point is None
    with pytest.raises(SweepError) as err:
        parse_sweep(sweep("grid = { density = [0.01], eloss_over_t = [-0.1, 0.1] }\n"
                          "seeds = [1]\n", base=DRYLESS))
    assert err.value.name == "eloss_over_t" and "-0.1" in err.value.point


def test_several_zip_groups_are_one_dimension_each():
    text = DRYLESS.replace("collisions = 100\n", "") + """[sweep]
seeds = [1]
[[sweep.zip]]
density = [0.01, 0.1]
collisions = [400, 100]
[[sweep.zip]]
eloss = [0.1, 0.2, 0.3]
restitution = [1.0, 1.0, 0.9]
"""
    spec = parse_sweep(text)
    assert [d.name for d in spec.dims] == ["density", "eloss", "seed"]
    assert spec.shape == (2, 3, 1)
    cfg = spec.tasks[spec.point_hash[3]].config
    assert (cfg["density"], cfg["collisions"], cfg["eloss"]) == (0.1, 100, 0.1)
    with pytest.raises(SweepError) as err:  # the first key of a zip labels the dimension
        parse_sweep(text.replace("eloss = [0.1, 0.2, 0.3]", "eloss = [0.1, 0.1, 0.3]"))
    assert err.value.name == "sweep.zip[1].eloss" and "distinct" in str(err.value)
