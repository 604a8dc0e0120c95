"""Extended-XYZ and GSD exports, read back by an independent parser and by gsd.hoomd."""

from __future__ import annotations

import re
import shlex

import gsd.hoomd
import numpy as np
import pytest

from wetgas.errors import ParameterError
from wetgas.io.export import bridge_counts, h5md_to_extxyz, h5md_to_gsd, write_extxyz, write_gsd
from wetgas.io.h5md import H5MDWriter
from wetgas.sim.state import SimState


def state(D=3, N=20, K=4, seed=0, step=123, time=4.25):
    rng = np.random.default_rng(seed)
    box = np.array([5.5, 6.0, 6.5][:D])
    pairs = set()
    while len(pairs) < K:
        i, j = sorted(rng.choice(N, 2, replace=False))
        pairs.add((int(i), int(j)))
    pos = rng.random((N, D)) * box
    pos[0] = 0.0  # on the lower box face
    pos[1] = np.nextafter(box, 0)  # just below the upper face
    return SimState(dim=D, box=box, pos=pos, vel=rng.normal(size=(N, D)), time=time,
                    bonds=sorted(pairs), bond_step=np.zeros(K, int),
                    counters={"collisions": step})


def parse_extxyz(text):
    """Minimal independent reader of the extended-XYZ blocks (key=value comment line)."""
    lines = text.splitlines()
    out, i = [], 0
    while i < len(lines):
        n = int(lines[i])
        info = dict(tok.split("=", 1) for tok in shlex.split(lines[i + 1]))
        props = info["Properties"].split(":")
        cols = [(props[k], props[k + 1], int(props[k + 2])) for k in range(0, len(props), 3)]
        rows = [ln.split() for ln in lines[i + 2:i + 2 + n]]
        data, c = {}, 0
        for name, kind, width in cols:
            conv = {"S": str, "R": float, "I": int}[kind]
            data[name] = np.array([[conv(r[c + w]) for w in range(width)] for r in rows])
            c += width
        assert all(len(r) == c for r in rows)
        out.append((info, data))
        i += 2 + n
    return out


def test_extxyz_exact_and_ovito_header(tmp_path):
    s = state()
    p = tmp_path / "t.xyz"
    assert write_extxyz(p, s) == 1
    (info, data), = parse_extxyz(p.read_text())
    lat = np.array(info["Lattice"].split(), float).reshape(3, 3)
    assert np.array_equal(lat, np.diag(s.box))
    assert info["pbc"] == "T T T"
    assert info["Properties"].startswith("species:S:1:pos:R:3:velo:R:3")
    assert int(info["Step"]) == 123 and float(info["Time"]) == 4.25
    assert np.array_equal(data["pos"], s.pos)  # 17 significant digits: exact
    assert np.array_equal(data["velo"], s.vel)
    assert set(data["species"].ravel()) == {"A"}
    assert np.all(data["radius"] == 0.5)
    counts = np.zeros(s.n, int)
    for i, j in s.bonds:  # counted here by a plain loop
        counts[i] += 1
        counts[j] += 1
    assert np.array_equal(data["bridges"].ravel(), counts)
    assert np.array_equal(bridge_counts(s.bonds, s.n), counts)


def test_extxyz_2d_padding_and_append(tmp_path):
    s1, s2 = state(D=2, seed=1, step=5), state(D=2, seed=2, step=9, time=7.0)
    p = tmp_path / "t2.xyz"
    write_extxyz(p, s1)
    write_extxyz(p, s2, append=True)
    blocks = parse_extxyz(p.read_text())
    assert len(blocks) == 2
    for (info, data), s in zip(blocks, (s1, s2), strict=True):
        assert info["pbc"] == "T T F"
        lat = np.array(info["Lattice"].split(), float).reshape(3, 3)
        assert np.array_equal(lat, np.diag([*s.box, 1.0]))
        assert np.array_equal(data["pos"][:, :2], s.pos) and np.all(data["pos"][:, 2] == 0)
        assert np.all(data["velo"][:, 2] == 0)
    assert [int(b[0]["Step"]) for b in blocks] == [5, 9]
    write_extxyz(p, [s1, s2, s1], steps=[1, 2, 3])  # replaces the file
    assert [int(b[0]["Step"]) for b in parse_extxyz(p.read_text())] == [1, 2, 3]


def test_extxyz_comment_line_is_plain_key_values(tmp_path):
    p = tmp_path / "t.xyz"
    write_extxyz(p, state())
    comment = p.read_text().splitlines()[1]
    assert re.fullmatch(r'(\w+=("[^"]*"|\S+) ?)+', comment)


def test_gsd_bonds_and_positions(tmp_path):
    s = state()
    p = tmp_path / "t.gsd"
    assert write_gsd(p, s) == 1
    write_gsd(p, state(seed=4, step=200), append=True)
    with gsd.hoomd.open(str(p), "r") as traj:
        assert len(traj) == 2
        f = traj[0]
        assert f.configuration.step == 123 and f.configuration.dimensions == 3
        assert np.array_equal(f.configuration.box, [*s.box, 0, 0, 0])
        assert f.particles.N == s.n and f.particles.types == ["A"]
        assert np.all(f.particles.diameter == 1.0)
        pos = f.particles.position
        assert pos.dtype == np.float32
        half = (s.box / 2).astype(np.float32)
        assert np.all(pos >= -half) and np.all(pos < half)  # inside the HOOMD box
        # undo the shift and compare on the periodic circle, to float32 accuracy
        d = (pos.astype(np.float64) + s.box / 2) - s.pos
        d -= s.box * np.round(d / s.box)
        assert np.max(np.abs(d)) <= 4 * np.finfo(np.float32).eps * s.box.max()
        assert np.allclose(f.particles.velocity, s.vel, rtol=1e-6, atol=1e-6)
        assert f.bonds.N == len(s.bonds) and f.bonds.types == ["bridge"]
        assert np.array_equal(f.bonds.group, s.bonds)
        assert f.log["wetgas/time"][0] == 4.25
        assert traj[1].configuration.step == 200


def test_gsd_2d(tmp_path):
    s = state(D=2, K=0)
    p = tmp_path / "t2.gsd"
    write_gsd(p, s)
    with gsd.hoomd.open(str(p), "r") as traj:
        f = traj[0]
        assert f.configuration.dimensions == 2
        assert np.array_equal(f.configuration.box, [*s.box, 0, 0, 0, 0])
        assert np.all(f.particles.position[:, 2] == 0) and f.bonds.N == 0


def test_convert_h5md(tmp_path):
    states = [state(seed=k, step=10 * k, time=float(k)) for k in range(3)]
    h = tmp_path / "t.h5md"
    with H5MDWriter(h, n=20, dim=3, box=states[0].box) as w:
        for st in states:
            w.append(st)
    assert h5md_to_extxyz(h, tmp_path / "t.xyz") == 3
    blocks = parse_extxyz((tmp_path / "t.xyz").read_text())
    for (info, data), st in zip(blocks, states, strict=True):
        assert np.array_equal(data["pos"], st.pos) and int(info["Step"]) == st.counter(
            "collisions")
    assert h5md_to_gsd(h, tmp_path / "t.gsd") == 3
    with gsd.hoomd.open(str(tmp_path / "t.gsd"), "r") as traj:
        assert [f.configuration.step for f in traj] == [0, 10, 20]
        assert np.array_equal(traj[2].bonds.group, states[2].bonds)


@pytest.mark.parametrize(("mut", "name"), [
    (lambda d: d.update(pos=np.zeros((3, 4))), "pos"),
    (lambda d: d.update(vel=np.zeros((2, 3))), "vel"),
    (lambda d: d.update(box=np.array([1.0, 0.0, 1.0])), "box"),
    (lambda d: d.update(pos=np.full((3, 3), np.nan)), "pos/vel"),
    (lambda d: d.update(bonds=np.array([[0, 3]])), "bonds"),
])
def test_export_rejects(tmp_path, mut, name):
    d = dict(pos=np.ones((3, 3)), vel=np.zeros((3, 3)), box=np.full(3, 4.0), time=0.0)
    mut(d)
    for fn in (write_extxyz, write_gsd):
        with pytest.raises(ParameterError) as info:
            fn(tmp_path / "x.out", d)
        assert info.value.name == name
    assert not (tmp_path / "x.out").exists()
    with pytest.raises(ParameterError):
        write_extxyz(tmp_path / "y.xyz", dict(d, pos=np.ones((3, 3))), species="A B")
