"""Checkpoints: bitwise round trip, corruption and mismatch refused, atomic on failure."""

from __future__ import annotations

import io
import os
import zipfile

import numpy as np
import pytest

import wetgas.io.checkpoint as ck
from wetgas.errors import ParameterError
from wetgas.io.checkpoint import (
    CheckpointCorruptError,
    CheckpointMismatchError,
    checkpoint_info,
    read_checkpoint,
    write_checkpoint,
)
from wetgas.runs.config import RunConfig
from wetgas.sim.state import SimState

HASH = "a" * 64


def make_state(seed=3, N=40, D=3, K=6):
    rng = np.random.default_rng(seed)
    box = np.array([7.25, 7.5, 8.0][:D])
    gen = np.random.default_rng(seed + 100)
    gen.random(17)  # advance: a state in mid-stream, not the seed's start
    pairs = set()
    while len(pairs) < K:
        i, j = sorted(rng.choice(N, 2, replace=False))
        pairs.add((int(i), int(j)))
    return SimState(
        dim=D, box=box, pos=rng.random((N, D)) * box,
        vel=rng.normal(size=(N, D)) * np.exp(rng.normal(size=(N, 1)) * 30),  # wide exponents
        time=float(np.nextafter(1234.5, np.inf)), bonds=sorted(pairs),
        bond_step=rng.integers(0, 5, K), dissipated=0.1 + 0.2,
        counters={"collisions": 2**40 + 3, "events": 2**62, "ruptures": 7},
        params={"model": "extended", "eloss": 0.1, "rcrit": 1.07, "steps": 16},
        rng_state=gen.bit_generator.state, bond_pending=rng.random(K) < 0.5)


def test_round_trip_bitwise(tmp_path):
    s = make_state()
    p = tmp_path / "s.ckpt.npz"
    digest = write_checkpoint(p, s, config_hash=HASH)
    r = read_checkpoint(p, expect_config_hash=HASH)
    assert isinstance(r, SimState) and r.equal(s)
    a, b = s.as_arrays(), r.as_arrays()
    assert a.keys() == b.keys()
    for k in a:  # every entry: same type, dtype, shape and bytes
        assert type(a[k]) is type(b[k]), k
        if isinstance(a[k], str):
            assert a[k] == b[k]
        else:
            assert np.asarray(a[k]).dtype == np.asarray(b[k]).dtype
            assert np.asarray(a[k]).tobytes() == np.asarray(b[k]).tobytes(), k
    assert r.counters == s.counters and r.params == s.params
    # the generator continues exactly where the original one would
    g1, g2 = np.random.default_rng(), np.random.default_rng()
    g1.bit_generator.state, g2.bit_generator.state = s.rng_state, r.rng_state
    assert np.array_equal(g1.random(1000), g2.random(1000))
    assert g1.integers(0, 2**63, 10).tolist() == g2.integers(0, 2**63, 10).tolist()
    info = checkpoint_info(p)
    assert info["sha256"] == digest and info["config_hash"] == HASH
    assert info["payload"] == "SimState" and info["format_version"] == ck.FORMAT_VERSION
    assert info["wetgas_version"]
    # readable with plain numpy too
    with np.load(p, allow_pickle=False) as z:
        assert np.array_equal(z["a.pos"], s.pos)


def test_round_trip_2d_and_no_bonds(tmp_path):
    s = make_state(D=2, K=0)
    p = tmp_path / "c.npz"
    write_checkpoint(p, s)
    assert read_checkpoint(p).equal(s)
    assert checkpoint_info(p)["config_hash"] is None


def test_mapping_payload_keeps_types(tmp_path):
    d = {"x": np.arange(6, dtype=np.int32).reshape(2, 3), "t": np.float64(0.1),
         "k": 2**70, "f": 1 / 3, "flag": True, "name": "wet ünï", "cfg": {"a": [1, 2.5]},
         "empty": np.zeros((0, 2))}
    p = tmp_path / "m.npz"
    write_checkpoint(p, d)
    with pytest.raises(ParameterError):
        write_checkpoint(tmp_path / "bad.npz", {"o": np.array([object()])})
    assert not (tmp_path / "bad.npz").exists()
    r = read_checkpoint(p)
    assert r.keys() == d.keys()
    assert r["x"].dtype == np.int32 and np.array_equal(r["x"], d["x"])
    assert type(r["t"]) is np.float64 and r["t"] == d["t"]
    assert type(r["k"]) is int and r["k"] == 2**70
    assert type(r["f"]) is float and r["f"].hex() == d["f"].hex()
    assert r["flag"] is True and r["name"] == d["name"] and r["cfg"] == d["cfg"]
    assert r["empty"].shape == (0, 2)


def test_config_hash_from_runconfig_and_mismatch(tmp_path):
    base = dict(dim=3, n=40, phi=0.05, model="minimal", eloss=0.1, rcrit=1.07,
                temperature=1.0, collisions=100, seed=1)
    cfg, other = RunConfig(**base), RunConfig(**{**base, "eloss": 0.2})
    p = tmp_path / "c.npz"
    write_checkpoint(p, make_state(), config=cfg)
    assert read_checkpoint(p, cfg.config_hash()).equal(make_state())
    with pytest.raises(CheckpointMismatchError) as info:
        read_checkpoint(p, expect_config_hash=other.config_hash())
    e = info.value
    assert e.name == "config_hash" and e.value == cfg.config_hash()
    assert e.expected == other.config_hash() and other.config_hash() in str(e)
    assert str(p) in str(e)
    write_checkpoint(p, make_state())  # no hash stored: any expectation is a mismatch
    with pytest.raises(CheckpointMismatchError):
        read_checkpoint(p, expect_config_hash=cfg.config_hash())


def test_flipped_byte_never_returns_wrong_data(tmp_path):
    s = make_state(N=12, K=3)
    p = tmp_path / "c.npz"
    write_checkpoint(p, s, config_hash=HASH)
    raw = p.read_bytes()
    q = tmp_path / "flipped.npz"
    refused = 0
    for pos in range(0, len(raw), 3):
        bad = bytearray(raw)
        bad[pos] ^= 0x10
        q.write_bytes(bytes(bad))
        try:
            r = read_checkpoint(q, expect_config_hash=HASH)
        except CheckpointCorruptError:
            refused += 1
            continue
        # a flip that is accepted must have hit bytes that carry no data (zip time stamps,
        # version-made-by fields ...): the state read back is still exactly the original
        assert r.equal(s), f"flip at byte {pos} returned altered data"
    assert refused > 0.8 * len(range(0, len(raw), 3))
    # a flip inside the position data is always refused
    start = raw.find(s.pos.tobytes())
    assert start > 0
    for pos in (start, start + 7, start + s.pos.nbytes - 1):
        bad = bytearray(raw)
        bad[pos] ^= 0x01
        q.write_bytes(bytes(bad))
        with pytest.raises(CheckpointCorruptError):
            read_checkpoint(q)


def test_checksum_catches_consistent_zip(tmp_path):
    """Tampered data in a well-formed archive (valid zip CRCs): only SHA-256 can see it."""
    s = make_state()
    p = tmp_path / "c.npz"
    write_checkpoint(p, s)
    with np.load(p) as z:
        members = {k: z[k] for k in z.files}
    members["a.pos"] = members["a.pos"].copy()
    members["a.pos"][3, 1] = np.nextafter(members["a.pos"][3, 1], 0)  # one ulp
    buf = io.BytesIO()
    np.savez(buf, **members)
    q = tmp_path / "tampered.npz"
    q.write_bytes(buf.getvalue())
    with zipfile.ZipFile(q) as zf:
        assert zf.testzip() is None  # the archive itself is fine
    with pytest.raises(CheckpointCorruptError, match="SHA-256"):
        read_checkpoint(q)
    members.pop("meta")
    buf = io.BytesIO()
    np.savez(buf, **members)
    q.write_bytes(buf.getvalue())
    with pytest.raises(CheckpointCorruptError, match="not a wetgas checkpoint"):
        read_checkpoint(q)


@pytest.mark.parametrize("frac", [0.0, 0.1, 0.5, 0.9, 0.999])
def test_truncated_refused(tmp_path, frac):
    p = tmp_path / "c.npz"
    write_checkpoint(p, make_state())
    raw = p.read_bytes()
    p.write_bytes(raw[: int(frac * len(raw))])
    with pytest.raises(CheckpointCorruptError):
        read_checkpoint(p)


def test_garbage_and_missing(tmp_path):
    p = tmp_path / "g.npz"
    p.write_bytes(os.urandom(1000))
    with pytest.raises(CheckpointCorruptError):
        read_checkpoint(p)
    with pytest.raises(FileNotFoundError):
        read_checkpoint(tmp_path / "nope.npz")


def test_failing_writer_leaves_no_partial_file(tmp_path, monkeypatch):
    p = tmp_path / "run.ckpt.npz"
    good = make_state(seed=1)
    write_checkpoint(p, good)

    def failing_savez(fh, members):
        fh.write(b"PK\x03\x04 half an archive")
        raise OSError("No space left on device")

    monkeypatch.setattr(ck, "_savez", failing_savez)
    with pytest.raises(OSError, match="No space left"):
        write_checkpoint(p, make_state(seed=2))
    assert os.listdir(tmp_path) == ["run.ckpt.npz"]  # no temporary file left behind
    assert read_checkpoint(p).equal(good)  # the previous checkpoint is intact
    fresh = tmp_path / "fresh.npz"
    with pytest.raises(OSError):
        write_checkpoint(fresh, make_state(seed=2))
    assert not fresh.exists() and os.listdir(tmp_path) == ["run.ckpt.npz"]


def test_unknown_format_version(tmp_path, monkeypatch):
    p = tmp_path / "c.npz"
    monkeypatch.setattr(ck, "FORMAT_VERSION", 99)
    write_checkpoint(p, make_state())
    monkeypatch.setattr(ck, "FORMAT_VERSION", 1)
    with pytest.raises(ck.CheckpointError, match="format version 99"):
        read_checkpoint(p)
