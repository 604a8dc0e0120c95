"""H5MD trajectories: layout checked with h5py, values exact, MDAnalysis reads positions."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

import wetgas
from wetgas.errors import ParameterError
from wetgas.io.h5md import (
    H5MDFormatError,
    H5MDWriter,
    mdanalysis_universe,
    read_h5md,
    read_h5md_frame,
)
from wetgas.runs.config import DEFAULT_STEPS, RunConfig, parse_config
from wetgas.sim.state import SimState

CFG = RunConfig(dim=3, n=30, phi=0.05, model="extended", eloss=0.1, rcrit=1.07,
                temperature=1.0, collisions=1000, seed=11,
                output={"dir": "out", "trajectory_every": 10, "formats": ["h5md", "gsd"]})


def frames(N=30, D=3, F=4, seed=0):
    """F frames with a varying number of bridges (0, 2, 5, 1, ...)."""
    rng = np.random.default_rng(seed)
    box = np.full(D, CFG.box_length)
    out = []
    for f in range(F):
        K = [0, 2, 5, 1, 3][f % 5]
        pairs = set()
        while len(pairs) < K:
            i, j = sorted(rng.choice(N, 2, replace=False))
            pairs.add((int(i), int(j)))
        bonds = np.array(sorted(pairs), np.int64).reshape(-1, 2)
        out.append(dict(pos=rng.random((N, D)) * box, vel=rng.normal(size=(N, D)),
                        time=0.1 * f + 1e-17 * f, step=10 * f, bonds=bonds,
                        bond_step=rng.integers(0, 16, K), box=box))
    return box, out


def write(path, D=3, F=4, **kw):
    box, fr = frames(D=D, F=F)
    with H5MDWriter(path, n=30, dim=D, box=box, **kw) as w:
        for f in fr:
            w.append(step=f["step"], pos=f["pos"], vel=f["vel"], time=f["time"],
                     bonds=f["bonds"], bond_step=f["bond_step"],
                     observables={"temperature": float(np.mean(f["vel"] ** 2)),
                                  "bound_pairs": len(f["bonds"])})
    return box, fr


def test_layout_and_exact_values_with_h5py(tmp_path):
    p = tmp_path / "t.h5md"
    box, fr = write(p, config=CFG, author="Test Author")
    with h5py.File(p, "r") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert f["h5md/author"].attrs["name"] == "Test Author"
        assert f["h5md/creator"].attrs["name"] == "wetgas"
        assert f["h5md/creator"].attrs["version"] == wetgas.__version__
        part = f["particles/all"]
        assert part["box"].attrs["dimension"] == 3
        assert [b.decode() for b in part["box"].attrs["boundary"]] == ["periodic"] * 3
        for name in ("position", "velocity"):
            v = part[f"{name}/value"]
            assert v.shape == (4, 30, 3) and v.dtype == np.float64
            assert v.maxshape == (None, 30, 3) and v.chunks is not None
        # one shared step/time pair (hard links), as H5MD allows
        for g in ("particles/all/velocity", "particles/all/box/edges",
                  "connectivity/all_bonds", "observables/temperature"):
            assert f[g]["step"].id == part["position/step"].id
            assert f[g]["time"].id == part["position/time"].id
        assert part["position/step"][:].tolist() == [0, 10, 20, 30]
        for i, x in enumerate(fr):
            assert np.array_equal(part["position/value"][i], x["pos"])
            assert np.array_equal(part["velocity/value"][i], x["vel"])
            assert part["position/time"][i] == x["time"]
            assert np.array_equal(part["box/edges/value"][i], box)
        bonds = f["connectivity/all_bonds"]
        assert bonds.attrs["particles_group"] is not None
        assert f[bonds.attrs["particles_group"]].name == "/particles/all"
        val = bonds["value"]
        assert val.shape == (4, 5, 2) and val.fillvalue == -1
        assert val.maxshape == (None, None, 2)
        for i, x in enumerate(fr):
            K = len(x["bonds"])
            assert np.array_equal(val[i, :K], x["bonds"])
            assert np.all(val[i, K:] == -1)
            assert np.array_equal(bonds["bond_step"][i, :K], x["bond_step"])
        par = f["parameters"]
        assert par.attrs["model"] == "extended" and par.attrs["seed"] == 11
        assert par.attrs["eloss"] == 0.1 and par.attrs["steps"] == DEFAULT_STEPS
        assert par.attrs["config_hash"] == CFG.config_hash()
        assert par.attrs["wetgas_version"] == wetgas.__version__
        assert par["output"].attrs["trajectory_every"] == 10
        assert list(par["output"].attrs["formats"]) == ["h5md", "gsd"]


def test_reader_round_trip(tmp_path):
    p = tmp_path / "t.h5md"
    box, fr = write(p, config=CFG)
    t = read_h5md(p)
    assert t.n_frames == 4
    assert t.step.tolist() == [0, 10, 20, 30]
    for i, x in enumerate(fr):
        assert np.array_equal(t.position[i], x["pos"])
        assert np.array_equal(t.velocity[i], x["vel"])
        assert t.time[i] == x["time"]
        assert np.array_equal(t.bonds[i], x["bonds"]) and t.bonds[i].shape[1] == 2
        assert np.array_equal(t.bond_step[i], x["bond_step"])
    assert t.observables["bound_pairs"].tolist() == [0, 2, 5, 1]
    assert parse_config(t.parameters["config_toml"]) == CFG
    p_norm = CFG.normalized()
    for k, v in p_norm.items():
        assert t.parameters[k] == v, k
    assert t.creator == {"name": "wetgas", "version": wetgas.__version__}
    one = read_h5md_frame(p, 2)
    assert np.array_equal(one["pos"], fr[2]["pos"]) and one["step"] == 20
    assert np.array_equal(one["bonds"], fr[2]["bonds"])
    s = SimState(dim=one["dim"], box=one["box"], pos=one["pos"], vel=one["vel"],
                 time=one["time"], bonds=one["bonds"], bond_step=one["bond_step"])
    assert s.n == 30 and np.array_equal(s.bonds, fr[2]["bonds"])
    assert read_h5md_frame(p)["step"] == 30
    with pytest.raises(ParameterError):
        read_h5md_frame(p, 4)


def test_mdanalysis_reads_positions(tmp_path):
    import MDAnalysis as mda  # in the test extra: installs from PyPI wheels in seconds
    p = tmp_path / "t.h5md"
    box, fr = write(p, config=CFG)
    u = mdanalysis_universe(p)
    assert len(u.atoms) == 30 and len(u.trajectory) == 4
    for ts in u.trajectory:
        x = fr[ts.frame]
        # MDAnalysis holds float32: equal to the float64 data rounded to float32
        assert np.array_equal(ts.positions, x["pos"].astype(np.float32))
        assert np.array_equal(ts.velocities, x["vel"].astype(np.float32))
        assert np.allclose(ts.dimensions, [*box, 90, 90, 90])
        assert ts.time == pytest.approx(x["time"])
        assert ts.data["step"] == x["step"]
    # the H5MD reader class directly, with a topology of the right size
    u2 = mda.Universe.empty(30, trajectory=False)
    u2.load_new(str(p), format="H5MD", convert_units=False)
    u2.trajectory[3]
    assert np.array_equal(u2.atoms.positions, fr[3]["pos"].astype(np.float32))


def test_two_dimensional(tmp_path):
    p = tmp_path / "t2.h5md"
    box, fr = write(p, D=2)
    t = read_h5md(p)
    assert t.position.shape == (4, 30, 2)
    assert np.array_equal(t.position[1], fr[1]["pos"])
    with h5py.File(p) as f:
        assert f["particles/all/box"].attrs["dimension"] == 2
    with pytest.raises(H5MDFormatError, match="3-D"):
        mdanalysis_universe(p)


def test_append_resume_and_checks(tmp_path):
    p = tmp_path / "t.h5md"
    box, fr = write(p, config=CFG)
    # restart from a checkpoint at step 10: frames 20 and 30 are dropped, then continued
    with H5MDWriter(p, n=30, dim=3, box=box, config=CFG, mode="a", resume_step=10) as w:
        assert w.n_frames == 2
        w.append(step=15, pos=fr[3]["pos"], vel=fr[3]["vel"], time=0.15,
                 bonds=fr[3]["bonds"], observables={"temperature": 1.0, "bound_pairs": 1})
    t = read_h5md(p)
    assert t.step.tolist() == [0, 10, 15]
    assert np.array_equal(t.position[2], fr[3]["pos"])
    assert np.array_equal(t.bonds[1], fr[1]["bonds"]) and len(t.bonds[2]) == 1
    assert t.observables["temperature"].shape == (3,)
    other = RunConfig(**{**CFG.normalized(), "seed": 12})
    with pytest.raises(H5MDFormatError, match="config hash"):
        H5MDWriter(p, n=30, dim=3, box=box, config=other, mode="a")
    with pytest.raises(H5MDFormatError, match="N, D"):
        H5MDWriter(p, n=31, dim=3, box=box, mode="a")
    with pytest.raises(H5MDFormatError, match="box"):
        H5MDWriter(p, n=30, dim=3, box=box * 2, mode="a")
    with pytest.raises(FileExistsError):
        H5MDWriter(p, n=30, dim=3, box=box, mode="x")


def test_append_from_simstate(tmp_path):
    rng = np.random.default_rng(2)
    box = np.array([6.0, 6.0, 6.0])
    s = SimState(dim=3, box=box, pos=rng.random((5, 3)) * 6, vel=rng.normal(size=(5, 3)),
                 time=2.5, bonds=[[1, 3]], bond_step=[2], counters={"collisions": 77})
    with H5MDWriter(tmp_path / "s.h5md", n=5, dim=3, box=box) as w:
        w.append(s)
    t = read_h5md(tmp_path / "s.h5md")
    assert t.step.tolist() == [77] and t.time.tolist() == [2.5]
    assert np.array_equal(t.position[0], s.pos)
    assert t.bonds[0].tolist() == [[1, 3]] and t.bond_step[0].tolist() == [2]


@pytest.mark.parametrize(("kw", "name"), [
    (dict(pos=np.zeros((29, 3))), "pos"),
    (dict(vel=np.full((30, 3), np.nan)), "vel"),
    (dict(time=float("inf")), "time"),
    (dict(step=0), "step"),  # not after the previous frame's step 0
    (dict(step=1.5), "step"),
    (dict(bonds=np.array([[3, 1]])), "bonds"),
    (dict(bonds=np.array([[0, 30]])), "bonds"),
    (dict(bonds=np.array([[0.0, 1.0]])), "bonds"),
    (dict(bonds=np.array([[0, 1]]), bond_step=np.array([1, 2])), "bond_step"),
    (dict(observables={"other": 1.0}), "observables"),
])
def test_append_rejects(tmp_path, kw, name):
    box, fr = frames(F=1)
    with H5MDWriter(tmp_path / "t.h5md", n=30, dim=3, box=box) as w:
        w.append(step=0, pos=fr[0]["pos"], vel=fr[0]["vel"], time=0.0,
                 observables={"temperature": 1.0})
        args = dict(step=5, pos=fr[0]["pos"], vel=fr[0]["vel"], time=1.0,
                    observables={"temperature": 1.0})
        args.update(kw)
        with pytest.raises(ParameterError) as info:
            w.append(**args)
        assert info.value.name == name
        assert w.n_frames == 1  # nothing half-written


@pytest.mark.parametrize(("kw", "name"), [
    (dict(n=0), "n"), (dict(dim=4), "dim"), (dict(box=[1.0, -1.0, 1.0]), "box"),
    (dict(box=[1.0, 1.0]), "box"), (dict(mode="r"), "mode"),
    (dict(compression="zstd"), "compression"), (dict(resume_step=3), "resume_step"),
])
def test_writer_rejects(tmp_path, kw, name):
    args = dict(n=3, dim=3, box=[4.0, 4.0, 4.0])
    args.update(kw)
    with pytest.raises(ParameterError) as info:
        H5MDWriter(tmp_path / "x.h5md", **args)
    assert info.value.name == name


def test_not_a_trajectory(tmp_path):
    p = tmp_path / "x.h5"
    with h5py.File(p, "w") as f:
        f["data"] = [1, 2, 3]
    with pytest.raises(H5MDFormatError):
        read_h5md(p)
    q = tmp_path / "y.h5md"
    q.write_bytes(b"not hdf5 at all")
    with pytest.raises(H5MDFormatError):
        read_h5md(q)
