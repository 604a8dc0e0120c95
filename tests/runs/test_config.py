"""Run configuration: TOML loading, every rejection, hash stability, TOML round trip."""

from __future__ import annotations

import hashlib
import math
import tomllib

import pytest

from wetgas.errors import ParameterError, WetgasError
from wetgas.runs.config import (
    DEFAULT_STEPS,
    ConfigError,
    OutputConfig,
    RunConfig,
    load_config,
    parse_config,
)

BASE = dict(dim=3, n=500, phi=0.039, model="minimal", eloss=0.1, rcrit=1.07,
            temperature=1.0, collisions=10_000, seed=7)

TOML = """
dim = 3
n = 500
phi = 0.039
model = "minimal"
eloss = 0.1
rcrit = 1.07
temperature = 1.0
collisions = 10_000
seed = 7

[output]
dir = "run1"
trajectory_every = 100
checkpoint_every = 1000
formats = ["h5md", "xyz"]
"""


def make(**kw):
    d = dict(BASE)
    for k, v in kw.items():
        if v is DROP:
            d.pop(k, None)
        else:
            d[k] = v
    return RunConfig(**d)


DROP = object()


def test_load_toml_file(tmp_path):
    p = tmp_path / "run.toml"
    p.write_text(TOML)
    c = load_config(p)
    assert (c.dim, c.n, c.model, c.seed) == (3, 500, "minimal", 7)
    assert c.output.dir == "run1" and c.output.formats == ["h5md", "xyz"]
    assert c.output.trajectory_every == 100 and c.output.checkpoint_every == 1000
    assert c.restitution == 1.0 and c.thermostat is False and c.warmup_collisions == 0
    assert c.steps is None and c.time is None


def test_derived_geometry_independent():
    # box from the definition phi = N v_D / L^D with v_D the volume of a sphere of
    # diameter 1 (4/3 pi (1/2)^3), computed here without the module's helper
    c = make(n=1000, phi=0.25)
    v3 = 4.0 / 3.0 * math.pi * 0.5**3
    assert c.box_length == pytest.approx((1000 * v3 / 0.25) ** (1 / 3), rel=1e-14)
    assert c.number_density == pytest.approx(1000 / c.box_length**3, rel=1e-14)
    c2 = make(dim=2, n=1000, phi=0.3)
    v2 = math.pi * 0.5**2
    assert c2.number_density * v2 == pytest.approx(0.3, rel=1e-14)
    c3 = make(phi=DROP, density=0.074)
    assert c3.packing_fraction == pytest.approx(0.074 * v3, rel=1e-14)
    assert c3.packing_fraction == pytest.approx(0.0387, abs=1e-4)  # the paper's 3.9 %


def test_defaults_and_normalisation():
    ext = make(model="extended")
    assert ext.steps == DEFAULT_STEPS
    assert make(model="extended", steps=DEFAULT_STEPS).config_hash() == ext.config_hash()
    dry = make(model="dry")
    assert dry.eloss is None and dry.rcrit is None
    assert make(model="dry", eloss=5.0, rcrit=2.0).config_hash() == dry.config_hash()
    assert make(model="dry", eloss=DROP, rcrit=DROP).config_hash() == dry.config_hash()


def test_frozen():
    c = make()
    with pytest.raises(Exception):
        c.n = 10


# ---------------------------------------------------------------------- rejections
REJECT = [
    # (overrides, key named, fragment of the allowed range)
    (dict(dim=4), "dim", "2 or 3"),
    (dict(dim=1), "dim", "2 or 3"),
    (dict(dim=3.0), "dim", "an integer"),
    (dict(n=1), "n", "N >= 2"),
    (dict(n=2.5), "n", "an integer"),
    (dict(n="500"), "n", "an integer"),
    (dict(n=True), "n", "an integer"),
    (dict(phi=0.0), "phi", "> 0"),
    (dict(phi=-0.1), "phi", "> 0"),
    (dict(phi=0.51), "phi", "(0, 0.5] for dim = 3"),
    (dict(dim=2, phi=0.61), "phi", "(0, 0.6] for dim = 2"),
    (dict(phi=float("nan")), "phi", "finite"),
    (dict(phi=float("inf")), "phi", "finite"),
    (dict(phi=DROP), "phi/density", "exactly one"),
    (dict(density=0.1), "phi/density", "exactly one"),
    (dict(phi=DROP, density=1.0), "density", "packing fraction <= 0.5"),
    (dict(phi=DROP, density=-1.0), "density", "> 0"),
    (dict(model="wet"), "model", "'dry', 'minimal', 'extended'"),
    (dict(model=3), "model", "a string"),
    (dict(model="extended", steps=0), "steps", "K >= 1"),
    (dict(steps=4), "steps", "only for model = 'extended'"),
    (dict(model="dry", steps=4), "steps", "only for model = 'extended'"),
    (dict(eloss=-0.1), "eloss", ">= 0"),
    (dict(eloss=float("nan")), "eloss", "finite"),
    (dict(eloss=DROP), "eloss", "required for model = 'minimal'"),
    (dict(model="dry", eloss=-1.0), "eloss", ">= 0"),
    (dict(rcrit=0.99), "rcrit", ">= 1"),
    (dict(rcrit=float("inf")), "rcrit", "finite"),
    (dict(rcrit=DROP, model="extended"), "rcrit", "required for model = 'extended'"),
    (dict(temperature=0.0), "temperature", "> 0"),
    (dict(temperature=float("nan")), "temperature", "finite"),
    (dict(temperature=DROP), "temperature", "required"),
    (dict(restitution=0.0), "restitution", "(0, 1]"),
    (dict(restitution=1.01), "restitution", "(0, 1]"),
    (dict(restitution=float("nan")), "restitution", "(0, 1]"),
    (dict(elastic_speed=-0.1), "elastic_speed", ">= 0"),
    (dict(elastic_speed=float("nan")), "elastic_speed", "finite"),
    (dict(thermostat="yes"), "thermostat", "true or false"),
    (dict(thermostat=1), "thermostat", "true or false"),
    (dict(warmup_collisions=-1), "warmup_collisions", ">= 0"),
    (dict(collisions=0), "collisions", "> 0"),
    (dict(collisions=DROP), "collisions/time", "exactly one"),
    (dict(time=5.0), "collisions/time", "exactly one"),
    (dict(collisions=DROP, time=0.0), "time", "> 0"),
    (dict(collisions=DROP, time=float("inf")), "time", "finite"),
    (dict(seed=-1), "seed", ">= 0"),
    (dict(seed=DROP), "seed", "required"),
    (dict(seed=1.5), "seed", "an integer"),
    (dict(foo=1), "foo", "no such key"),
    (dict(Phi=0.1), "Phi", "no such key"),
    (dict(output={"foo": 1}), "output.foo", "no such key"),
    (dict(output={"trajectory_every": -1}), "output.trajectory_every", ">= 0"),
    (dict(output={"checkpoint_every": -5}), "output.checkpoint_every", ">= 0"),
    (dict(output={"formats": ["pdb"]}), "output.formats", "one of"),
    (dict(output={"formats": []}), "output.formats", "non-empty"),
    (dict(output={"formats": ["h5md", "h5md"]}), "output.formats", "without duplicates"),
    (dict(output={"formats": "h5md"}), "output.formats", "a list"),
    (dict(output={"dir": ""}), "output.dir", "non-empty"),
    (dict(output=5), "output", "a table"),
    # box too small: L = (2 / (0.5 * 6 / pi))^(1/3) = 1.38 < 2 sigma
    (dict(n=2, phi=0.5), "n", "box edge L"),
    # wet: L = 2.25 > 2 sigma but < 2 r_crit = 3
    (dict(n=4, phi=0.18, rcrit=1.5), "rcrit", "r_crit < L/2"),  # the bridge, not n
]


@pytest.mark.parametrize(("over", "key", "allowed"), REJECT,
                         ids=[f"{k}-{i}" for i, (_, k, _) in enumerate(REJECT)])
def test_rejections_name_key_value_and_range(over, key, allowed):
    with pytest.raises(ConfigError) as info:
        make(**over)
    e = info.value
    assert isinstance(e, ParameterError) and isinstance(e, WetgasError)
    assert e.name == key
    assert allowed in e.allowed
    assert key in str(e) and allowed in str(e)
    if key in over and over[key] is not DROP and not isinstance(over[key], dict):
        assert repr(over[key]) in str(e) or str(over[key]) in str(e)


def test_boundaries_accepted():
    make(phi=0.5, n=4000)
    make(dim=2, phi=0.6, n=4000)
    make(rcrit=1.0)
    make(eloss=0.0)
    make(restitution=1.0, temperature=1e-12)
    make(model="extended", steps=1)


def test_several_errors_reported():
    with pytest.raises(ConfigError) as info:
        make(n=1, seed=-1, output={"bogus": 1})
    names = {info.value.name, *(o.name for o in info.value.others)}
    assert {"n", "seed", "output.bogus"} <= names
    assert "2 more" in str(info.value)


@pytest.mark.parametrize(("line", "key"), [
    ("phi = nan", "phi"), ("phi = inf", "phi"), ("temperature = -inf", "temperature"),
    ("eloss = nan", "eloss"), ("rcrit = +nan", "rcrit"), ("restitution = nan", "restitution"),
])
def test_toml_nan_inf_rejected(line, key):
    text = TOML.replace(f"\n{key} =", f"\n#{key} =", 1).replace("[output]",
                                                                   f"{line}\n\n[output]", 1)
    assert math.isnan(tomllib.loads(text)[key]) or math.isinf(tomllib.loads(text)[key])
    with pytest.raises(ConfigError) as info:
        parse_config(text)
    assert info.value.name == key


def test_bad_toml_and_file_named(tmp_path):
    with pytest.raises(ConfigError) as info:
        parse_config("dim = = 3")
    assert info.value.name == "toml"
    p = tmp_path / "bad.toml"
    p.write_text(TOML.replace("n = 500", "n = 1"))
    with pytest.raises(ConfigError, match="bad.toml") as info:
        load_config(p)
    assert info.value.name == "n"
    p.write_bytes(b"\xff\xfe dim = 3")
    with pytest.raises(ConfigError):
        load_config(p)
    with pytest.raises(ConfigError):
        RunConfig.from_dict([1, 2])


# ---------------------------------------------------------------------- hash and TOML
def test_hash_stable_and_sensitive():
    a = parse_config(TOML)
    # same content, other key order and number spelling (1 vs 1.0, 10000 vs 10_000)
    shuffled = TOML.replace("temperature = 1.0", "").replace(
        "dim = 3", "temperature = 1\ndim = 3").replace("10_000", "10000")
    b = parse_config(shuffled)
    assert a.config_hash() == b.config_hash()
    assert len(a.config_hash()) == 64 and int(a.config_hash(), 16) >= 0
    # the output table does not enter the default hash, but does with include_output
    c = parse_config(TOML.replace('dir = "run1"', 'dir = "elsewhere"'))
    assert c.config_hash() == a.config_hash()
    assert c.config_hash(include_output=True) != a.config_hash(include_output=True)
    # physics, run length and seed do enter it
    for old, new in [("eloss = 0.1", "eloss = 0.1000000001"), ("seed = 7", "seed = 8"),
                     ("collisions = 10_000", "collisions = 10_001"),
                     ('model = "minimal"', 'model = "extended"')]:
        assert parse_config(TOML.replace(old, new)).config_hash() != a.config_hash()
    # pinned normal form (sorted keys, defaults filled in, None dropped, compact JSON):
    # a change of normalisation would silently orphan every stored sweep result
    canonical = ('{"collisions":10000,"dim":3,"eloss":0.1,"model":"minimal","n":500,'
                 '"phi":0.039,"rcrit":1.07,"restitution":1.0,"seed":7,"temperature":1.0,'
                 '"thermostat":false,"warmup_collisions":0}')
    assert a.config_hash() == hashlib.sha256(canonical.encode()).hexdigest()


CONFIGS = [
    BASE,
    dict(BASE, model="dry"),
    dict(BASE, model="extended", steps=64, thermostat=True, warmup_collisions=500),
    {**{k: v for k, v in BASE.items() if k not in ("phi", "collisions")},
     "density": 0.074, "time": 12.5, "dim": 2, "restitution": 0.9},
    dict(BASE, output=OutputConfig(dir='out "quoted" \\ ünï', formats=["gsd", "h5md"],
                                   trajectory_every=3)),
    dict(BASE, eloss=1e-300, rcrit=1.0000000000000002, temperature=0.1 + 0.2),
]


@pytest.mark.parametrize("kw", CONFIGS)
def test_to_toml_round_trip(kw):
    c = RunConfig(**kw)
    text = c.to_toml()
    data = tomllib.loads(text)  # valid TOML for the standard-library parser
    back = RunConfig.from_dict(data)
    assert back == c
    assert back.config_hash(include_output=True) == c.config_hash(include_output=True)
    for k, v in c.normalized().items():  # every float survives bit for bit
        if isinstance(v, float):
            assert data[k].hex() == v.hex()


def test_model_validate_raises_config_error():
    with pytest.raises(ConfigError):
        RunConfig.model_validate(dict(BASE, n=0))


def test_run_kwargs():
    c = make(phi=DROP, density=0.074)
    kw = c.run_kwargs()
    assert kw["phi"] == c.packing_fraction and "density" not in kw and "output" not in kw
    assert "steps" not in kw and "time" not in kw and kw["collisions"] == 10_000
    assert "eloss" not in make(model="dry").run_kwargs()
    assert make(model="extended").run_kwargs()["steps"] == DEFAULT_STEPS


def test_from_dict_reports_every_problem_like_the_constructor():
    bad = dict(dim=3, n=1, phi=0.1, model="minimal", eloss=-1.0, rcrit=0.5,
               temperature=1.0, collisions=10, seed=1)
    with pytest.raises(ConfigError) as via_dict:
        RunConfig.from_dict(bad)
    names = {via_dict.value.name, *(e.name for e in via_dict.value.others)}
    assert names == {"n", "eloss", "rcrit"}


def test_elastic_speed_zero_is_no_threshold_and_keeps_the_hash():
    base = RunConfig.from_dict(BASE)
    assert base.elastic_speed is None
    zero = RunConfig.from_dict(dict(BASE, elastic_speed=0))
    assert zero.elastic_speed is None and zero.config_hash() == base.config_hash()
    some = RunConfig.from_dict(dict(BASE, elastic_speed=0.01))
    assert some.elastic_speed == 0.01 and some.config_hash() != base.config_hash()
    assert parse_config(some.to_toml()).elastic_speed == 0.01
