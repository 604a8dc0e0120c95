"""``lyapunov.full_method`` in the run layer: the key, its validation, the hash of older
configurations, the method reaching the tangent driver and the summary, and resume
(including a checkpoint written before the key and the halves existed)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from wetgas.errors import ParameterError
from wetgas.io.checkpoint import read_checkpoint, write_checkpoint
from wetgas.runs.config import ConfigError, LyapunovConfig, load_config
from wetgas.runs.lyapunov import WALL_KEYS, LyapunovFiles, run_lyapunov
from wetgas.runs.simulate import RunInterrupted
from wetgas.sim.initial import random_state
from wetgas.tangent.spectrum import lyapunov_spectrum

pytestmark = pytest.mark.usefixtures("warm_engine")

BASE = dict(dim=2, n=16, density=0.05, model="minimal", eloss=0.1, rcrit=1.1,
            temperature=1.0, seed=3)


def make(lyap=None, **over):
    d = {**BASE, **over}
    d["lyapunov"] = {"transient": 100, "collisions": 600, "blocks": 4, **(lyap or {})}
    return LyapunovConfig.from_dict(d)


def physics(summary):
    return {k: v for k, v in summary.items() if k not in WALL_KEYS}


#: Hashes of these configurations computed before ``full_method`` existed (commit
#: aeb7a0b's config.py): the default must keep them, so old checkpoints still resume.
OLD_HASHES = [
    ({}, {}, "19495ba12f5da59e7da356f252a7ccd141bed9aa615db3a040f347ef7ad9640b"),
    ({}, {"thermostat": "rescale"},
     "5863741799219455b1bf7dec8820b61239e2cc544f5c82b7a4229dbb93bdf4a2"),
    ({"k": 32}, {}, "cd062bb2500adec4f758e82a7a6786e4ca128480b65d87407350fed28cca9dbc"),
]


@pytest.mark.parametrize("lyap, over, old", OLD_HASHES)
def test_the_default_keeps_the_hash_of_configurations_older_than_the_key(lyap, over, old):
    assert make(lyap, **over).config_hash() == old
    assert make({**lyap, "full_method": "auto"}, **over).config_hash() == old
    # where the halves do not apply, 'direct' is what 'auto' means: one configuration
    if lyap or over:
        assert make({**lyap, "full_method": "direct"}, **over).config_hash() == old


def test_the_key_round_trips_through_toml(tmp_path):
    auto, halves, direct = (make({"full_method": m}) for m in ("auto", "halves", "direct"))
    assert "full_method" not in auto.normalized()["lyapunov"]
    assert halves.lyapunov.full_method == "halves" and direct.lyapunov.full_method == "direct"
    assert len({c.config_hash() for c in (auto, halves, direct)}) == 3
    for cfg in (auto, halves, direct, make({"full_method": "direct"}, thermostat=True)):
        path = tmp_path / "run.toml"
        path.write_text(cfg.to_toml())
        back = load_config(path, kind=LyapunovConfig)
        assert back == cfg and back.config_hash() == cfg.config_hash()
    assert 'full_method = "halves"' in halves.to_toml()
    # None, the stored form of "auto", is accepted from Python (TOML has no null)
    assert make({"full_method": None}).config_hash() == auto.config_hash()


@pytest.mark.parametrize("lyap, over, allowed", [
    ({"full_method": "mirror"}, {}, '"auto"'),
    ({"full_method": 2}, {}, '"halves", "direct"'),
    ({"full_method": "halves"}, {"thermostat": "rescale"}, "kicks are singular"),
    ({"full_method": "halves"}, {"thermostat": "andersen"}, "no thermostat"),
    ({"full_method": "halves", "k": 32}, {}, "k = 2 D N = 64"),
])
def test_bad_values_and_halves_where_they_cannot_apply_are_refused(lyap, over, allowed):
    with pytest.raises(ConfigError) as info:
        make(lyap, **over)
    assert info.value.name == "lyapunov.full_method" and allowed in info.value.allowed


@pytest.mark.parametrize("lyap, over, used", [
    ({}, {}, "halves"), ({"full_method": "direct"}, {}, "direct"),
    ({"full_method": "halves"}, {}, "halves"), ({}, {"thermostat": "rescale"}, "direct"),
    ({"k": 32}, {}, "direct"),
])
def test_the_method_reaches_the_driver_and_the_summary(lyap, over, used):
    """The summary is the spectrum of lyapunov_spectrum called by hand with the method
    the summary reports (bitwise), and the two methods differ in the lower half only."""
    got = run_lyapunov(make(lyap, **over))
    assert got["full_method"] == used
    st = random_state(2, 16, 0.05 * math.pi / 4, temperature=1.0, seed=3, rcrit=1.1)
    ref = lyapunov_spectrum(st, model="minimal", eloss=0.1, rcrit=1.1, collisions=600,
                            blocks=4, transient=100, seed=3, full_method=used,
                            thermostat=over.get("thermostat", False), k=lyap.get("k"))
    assert ref.full_method == used
    lam = np.array([-math.inf if x is None else x for x in got["exponents"]])
    assert np.array_equal(lam, ref.exponents)
    assert got["ks_entropy"] == ref.ks_entropy


def test_halves_and_direct_agree_within_block_errors():
    h, d = (run_lyapunov(make({"full_method": m})) for m in ("halves", "direct"))
    lh, ld = np.array(h["exponents"]), np.array(d["exponents"])
    # the upper half is the same forward computation on the same trajectory; the lower
    # half another one (the adjoint's), equal within 3 sigma of the 4-block errors
    assert np.allclose(lh[:32], ld[:32], rtol=0, atol=1e-6 * ld[0])
    assert not np.array_equal(lh[32:], ld[32:])
    assert np.all(np.abs(lh - ld) <= 3.0 * np.hypot(h["errors"], d["errors"]))
    assert h["ks_entropy"] == pytest.approx(d["ks_entropy"], rel=1e-8)


def _stopped(cfg, out):
    with pytest.raises(RunInterrupted):
        run_lyapunov(cfg, out=out, progress=lambda info: info["collisions"] >= 300)


@pytest.mark.parametrize("method", ["halves", "direct"])
def test_resume_with_the_key_is_bitwise(tmp_path, method):
    cfg = make({"chunk": 100, "full_method": method})
    full = run_lyapunov(cfg)
    _stopped(cfg, tmp_path / "run")
    resumed = run_lyapunov(cfg, out=tmp_path / "run", resume=True)
    assert physics(resumed) == physics(full) and resumed["full_method"] == method
    # the other method is another run: refused, naming the key
    other = make({"chunk": 100, "full_method": {"halves": "direct"}.get(method, "halves")})
    _stopped(cfg, tmp_path / "again")
    with pytest.raises(ParameterError) as e:
        run_lyapunov(other, out=tmp_path / "again", resume=True)
    assert e.value.name == "config" and "lyapunov.full_method" in str(e.value)


def test_a_checkpoint_from_before_the_key_resumes_direct_and_bitwise(tmp_path):
    """A run directory written before the halves: config.toml without the key, a
    checkpoint keyed by the old hash whose run arguments record no full_method.  Made
    here from a direct run by removing the key; the default configuration resumes it
    with the direct method it was started with."""
    auto, direct = make({"chunk": 100}), make({"chunk": 100, "full_method": "direct"})
    full = run_lyapunov(direct)
    out = tmp_path / "old"
    _stopped(direct, out)
    files = LyapunovFiles(out)
    d = read_checkpoint(files.checkpoint, as_arrays=True)
    args = json.loads(np.asarray(d["config_json"]).item())
    del args["full_method"]
    d["config_json"] = json.dumps(args)
    write_checkpoint(files.checkpoint, d, config=auto)
    files.config.write_text(auto.to_toml())
    resumed = run_lyapunov(auto, out=out, resume=True)
    assert resumed["full_method"] == "direct"
    assert resumed["exponents"] == full["exponents"] and resumed["errors"] == full["errors"]
    assert resumed["config_hash"] == auto.config_hash() != direct.config_hash()
