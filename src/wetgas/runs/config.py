"""Run configuration of the event-driven simulation: validated models, TOML in and out.

Units: sigma = 1 (diameter), m = 1, k_B = 1; ``temperature`` T is defined by
<m v^2 / 2> = D T / 2, ``eloss`` (the bridge rupture energy E_loss) is in the same energy
units as ``temperature``, ``rcrit`` in units of sigma, times in sigma sqrt(m / (k_B T_unit))
(the engine's time unit).

A configuration on disk is a TOML file::

    dim = 3
    n = 4000
    phi = 0.039            # or: density = 0.074  (n sigma^D); exactly one of the two
    model = "minimal"      # "dry" | "minimal" | "extended"
    eloss = 0.1
    rcrit = 1.07
    temperature = 1.0
    collisions = 1_000_000 # or: time = 50.0; exactly one of the two
    seed = 42

    [output]
    dir = "run1"
    trajectory_every = 10000   # collisions between trajectory frames; 0 = none
    checkpoint_every = 100000  # collisions between checkpoints; 0 = none
    formats = ["h5md"]         # any of "h5md", "xyz", "gsd"

Every mistake raises :class:`ConfigError` (a :class:`~wetgas.errors.ParameterError`) that
names the key (dotted for the output table, e.g. ``output.trajectory_every``), the value
and the allowed range; unknown keys, NaN and inf are rejected.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tomllib
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError, field_validator, model_validator

from wetgas.errors import ParameterError

__all__ = [
    "ConfigError",
    "OutputConfig",
    "GasConfig",
    "RunConfig",
    "LyapunovConfig",
    "LyapunovTable",
    "TransportConfig",
    "TransportTable",
    "THERMOSTATS",
    "DEFAULT_ANDERSEN_FRACTION",
    "MODELS",
    "FORMATS",
    "MAX_PHI",
    "DEFAULT_STEPS",
    "load_config",
    "parse_config",
    "unit_volume",
]

MODELS = ("dry", "minimal", "extended")
#: Spellings of the ``thermostat`` key and what each is stored as.
THERMOSTATS = {"none": False, "rescale": True, "andersen": "andersen"}
#: Fraction of the particles an Andersen kick re-draws when ``andersen_fraction`` is not
#: given (the engine's and the tangent driver's default).
DEFAULT_ANDERSEN_FRACTION = 0.1
FORMATS = ("h5md", "xyz", "gsd")
#: Largest packing fraction the initialiser is asked to reach, per dimension.
MAX_PHI = {2: 0.6, 3: 0.5}
#: Staircase steps used for ``model = "extended"`` when ``steps`` is not given (the same
#: default as ``wetgas.sim.quick.run_simulation``).
DEFAULT_STEPS = 8
#: Largest collision count a key may hold (the engine's int64 counters are far larger;
#: 1e15 collisions are years of computing at 1e7 per second).
MAX_COLLISIONS = 10**15
#: Largest particle number a configuration may name (int32 particle indices); whether the
#: machine holds the run is checked when it starts (runs.simulate).
MAX_N = 2**31 - 1
#: Largest staircase step count and seed.
MAX_STEPS = 10**6
MAX_SEED = 2**63 - 1
#: Values of ``lyapunov.full_method`` ("auto": the halves wherever they apply).
FULL_METHODS = ("auto", "halves", "direct")
#: Most error-bar blocks of a tangent run (each holds k accumulators).
MAX_BLOCKS = 10**5


class ConfigError(ParameterError):
    """A run configuration is invalid: names the key, the value and the allowed range.

    Attributes
    ----------
    name, value, allowed
        As for :class:`~wetgas.errors.ParameterError`; ``name`` is the dotted key.
    others : list of ConfigError
        Further problems found in the same configuration (may be empty).
    """

    def __init__(self, name: str, value, allowed: str, others: list | None = None):
        super().__init__(name, value, allowed)
        self.others = list(others or [])
        if self.others:
            more = "; ".join(str(e) for e in self.others)
            self.args = (f"{self.args[0]} (and {len(self.others)} more: {more})",)


class _Missing:
    def __repr__(self) -> str:
        return "<missing>"


_MISSING = _Missing()

_TYPE_WORDS = {
    "int_type": "an integer",
    "int_parsing": "an integer",
    "int_from_float": "an integer",
    "float_type": "a real number",
    "float_parsing": "a real number",
    "bool_type": "true or false",
    "string_type": "a string",
    "list_type": "a list (TOML array)",
    "model_type": "a table",
    "dict_type": "a table",
}


def unit_volume(dim: int) -> float:
    """Volume of one particle of diameter sigma = 1 in ``dim`` dimensions (pi/4 or pi/6)."""
    return math.pi / 4.0 if dim == 2 else math.pi / 6.0


_BASE = ConfigDict(extra="forbid", strict=True, frozen=True, validate_default=False)


class _Model(BaseModel):
    """Base: pydantic validation errors are re-raised as :class:`ConfigError`."""

    model_config = _BASE

    def __init__(self, **data: Any):
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise _convert(exc, type(self)) from None

    @classmethod
    def model_validate(cls, obj, **kwargs):  # noqa: D102 - pydantic API
        try:
            return super().model_validate(obj, **kwargs)
        except ValidationError as exc:
            raise _convert(exc, cls) from None


def _convert(exc: ValidationError, cls) -> ConfigError:
    errors = []
    for err in exc.errors(include_url=False):
        loc = ".".join(str(p) for p in err["loc"])
        ctx = err.get("ctx") or {}
        inner = ctx.get("error")
        if isinstance(inner, ConfigError) and loc:  # from a nested table: prefix its key
            for e in [inner, *inner.others]:
                name = e.name if e.name.startswith(loc + ".") else f"{loc}.{e.name}"
                errors.append(ConfigError(name, e.value, e.allowed))
            continue
        if isinstance(inner, ParameterError):  # raised by our validators: already named
            for e in [inner, *getattr(inner, "others", [])]:
                errors.append(ConfigError(e.name, e.value, e.allowed))
            continue
        kind = err["type"]
        if kind == "missing":
            errors.append(ConfigError(loc, _MISSING, "a required key"))
        elif kind == "extra_forbidden":
            known = _known_keys(cls, err["loc"][:-1])
            errors.append(ConfigError(loc, err.get("input"),
                                      f"no such key (known keys: {', '.join(known)})"))
        elif kind in _TYPE_WORDS:
            errors.append(ConfigError(loc, err.get("input"), _TYPE_WORDS[kind]))
        else:
            errors.append(ConfigError(loc or cls.__name__, err.get("input"), err["msg"]))
    first, rest = errors[0], errors[1:]
    return ConfigError(first.name, first.value, first.allowed, rest)


def _known_keys(cls, loc) -> list[str]:
    model = cls
    for part in loc:
        field = model.model_fields.get(part)
        if field is None or not isinstance(field.annotation, type) or not issubclass(
                field.annotation, BaseModel):
            break
        model = field.annotation
    return sorted(model.model_fields)


class OutputConfig(_Model):
    """The ``[output]`` table: where and how often the run writes files.

    Parameters
    ----------
    dir : str or None
        Output directory (created by the run); ``None`` writes no files.
    trajectory_every : int
        Collisions between trajectory frames, ``>= 0``; 0 writes no trajectory.
    checkpoint_every : int
        Collisions between checkpoints, ``>= 0``; 0 writes only the final checkpoint
        (and the one written on Ctrl-C).
    formats : list of {'h5md', 'xyz', 'gsd'}
        Trajectory formats, no duplicates, at least one.
    """

    dir: str | None = None
    trajectory_every: int = 0
    checkpoint_every: int = 0
    formats: list[str] = ["h5md"]

    @field_validator("dir")
    @classmethod
    def _dir(cls, v):
        if v is not None and (v.strip() == "" or "\x00" in v):
            raise ParameterError("output.dir", v, "a non-empty path without NUL characters")
        return v

    @field_validator("trajectory_every", "checkpoint_every")
    @classmethod
    def _every(cls, v, info):
        if not 0 <= v <= MAX_COLLISIONS:
            raise ParameterError(f"output.{info.field_name}", v, "an integer >= 0 and <= "
                                 f"{MAX_COLLISIONS:.0e} (collisions; 0 = never)")
        return v

    @field_validator("formats")
    @classmethod
    def _formats(cls, v):
        if not v:
            raise ParameterError("output.formats", v, f"a non-empty list drawn from {FORMATS}")
        for f in v:
            if f not in FORMATS:
                raise ParameterError("output.formats", f, f"one of {FORMATS}")
        if len(set(v)) != len(v):
            raise ParameterError("output.formats", v, "a list without duplicates")
        return v


class GasConfig(_Model):
    """The gas of a run and its thermostat: the keys ``simulate`` and ``lyapunov`` share.

    Not used on its own: :class:`RunConfig` adds the run length and the ``[output]``
    table, :class:`LyapunovConfig` the ``[lyapunov]`` table.

    Parameters
    ----------
    dim : {2, 3}
        Spatial dimension D.
    n : int
        Number of particles N, ``>= 2``.
    phi : float, optional
        Packing fraction N v_D / L^D with v_D = pi/4 (D = 2) or pi/6 (D = 3);
        ``0 < phi <= 0.6`` (D = 2) or ``<= 0.5`` (D = 3).  Exactly one of ``phi`` and
        ``density``.
    density : float, optional
        Reduced number density n sigma^D, with the same limits expressed through phi.
    model : {'dry', 'minimal', 'extended'}
        ``dry``: hard spheres, no bridges; ``minimal``: hysteretic square well (Minimal
        Capillary Model); ``extended``: the Extended model's force law as a staircase.
    steps : int, optional
        Staircase steps K >= 1; only for ``model = 'extended'`` (default
        :data:`DEFAULT_STEPS`).
    eloss : float
        Bridge rupture energy E_loss >= 0 in the energy units of ``temperature``.  Required
        for wet models; ignored (and stored as ``None``) for ``dry``.
    rcrit : float
        Rupture distance r_crit >= 1 in units of sigma.  Required for wet models; ignored
        (stored as ``None``) for ``dry``.
    temperature : float
        Initial granular temperature T0 > 0 (and the thermostat's target).
    restitution : float
        Core coefficient of normal restitution e, ``0 < e <= 1`` (default 1).
    elastic_speed : float, optional
        Core impacts with normal speed below it bounce elastically, ``>= 0``; 0 is stored
        as ``None`` (no threshold), so configurations without it keep their hash.
    thermostat : {False, True, 'rescale', 'andersen', 'none'}
        ``False`` / ``'none'`` (default): free cooling.  ``True`` / ``'rescale'``: every
        ``thermostat_every`` collisions the velocities are rescaled to T0 (the shape of
        their distribution is kept).  ``'andersen'``: a fraction ``andersen_fraction`` of
        the velocities is re-drawn from Maxwell's distribution at T0, then all rescaled.
        Stored as ``False``, ``True`` or ``'andersen'``, so ``'rescale'`` and ``true``
        are one configuration with one hash (that of the older boolean key).
    thermostat_every : int, optional
        Collisions between thermostat kicks, ``>= 1``; only with a thermostat.  Its
        default and meaning per command: :class:`RunConfig`, :class:`LyapunovConfig`.
    andersen_fraction : float, optional
        Fraction of the particles re-drawn per Andersen kick, ``0 < f <= 1``; only for
        ``thermostat = 'andersen'``, where it defaults to
        :data:`DEFAULT_ANDERSEN_FRACTION`.
    seed : int
        Root seed, ``>= 0``.

    Raises
    ------
    ConfigError
        Naming the key, the value and the allowed range.
    """

    dim: int
    n: int
    phi: float | None = None
    density: float | None = None
    model: str
    steps: int | None = None
    eloss: float | None = None
    rcrit: float | None = None
    temperature: float
    restitution: float = 1.0
    elastic_speed: float | None = None
    thermostat: bool | str = False
    thermostat_every: int | None = None
    andersen_fraction: float | None = None
    seed: int

    # ----------------------------------------------------------------- single fields
    @field_validator("dim")
    @classmethod
    def _dim(cls, v):
        if v not in (2, 3):
            raise ParameterError("dim", v, "2 or 3")
        return v

    @field_validator("n")
    @classmethod
    def _n(cls, v):
        if not 2 <= v <= MAX_N:
            raise ParameterError("n", v, f"an integer N >= 2 and <= {MAX_N}")
        return v

    @field_validator("model")
    @classmethod
    def _model(cls, v):
        if v not in MODELS:
            raise ParameterError("model", v, f"one of {MODELS}")
        return v

    @field_validator("steps")
    @classmethod
    def _steps(cls, v):
        if v is not None and not 1 <= v <= MAX_STEPS:
            raise ParameterError("steps", v, f"an integer K >= 1 and <= {MAX_STEPS:.0e}")
        return v

    @field_validator("phi", "density", "temperature")
    @classmethod
    def _positive(cls, v, info):
        if v is None:
            return v
        if not (math.isfinite(v) and v > 0):
            raise ParameterError(info.field_name, v, "a finite number > 0")
        return float(v)

    @field_validator("eloss")
    @classmethod
    def _eloss(cls, v):
        if v is None:
            return v
        if not (math.isfinite(v) and v >= 0):
            raise ParameterError("eloss", v, "a finite number >= 0 (energy units of "
                                 "temperature)")
        return float(v)

    @field_validator("rcrit")
    @classmethod
    def _rcrit(cls, v):
        if v is None:
            return v
        if not (math.isfinite(v) and v >= 1.0):
            raise ParameterError("rcrit", v, "a finite r_crit >= 1 (units of sigma)")
        return float(v)

    @field_validator("restitution")
    @classmethod
    def _restitution(cls, v):
        if not 0.0 < v <= 1.0:  # False for NaN
            raise ParameterError("restitution", v, "0 < e <= 1: (0, 1]")
        return float(v)

    @field_validator("elastic_speed")
    @classmethod
    def _elastic_speed(cls, v):
        if v is None:
            return v
        if not (math.isfinite(v) and v >= 0.0):
            raise ParameterError("elastic_speed", v, "a finite impact speed >= 0")
        return float(v) if v > 0.0 else None

    @field_validator("thermostat", mode="before")
    @classmethod
    def _thermostat(cls, v):
        if isinstance(v, bool):
            return v
        if isinstance(v, str) and v in THERMOSTATS:
            return THERMOSTATS[v]
        raise ParameterError("thermostat", v, "true or false, or one of \"none\", "
                             "\"rescale\", \"andersen\" (true means \"rescale\")")

    @field_validator("thermostat_every")
    @classmethod
    def _thermostat_every(cls, v):
        if v is not None and not 1 <= v <= MAX_COLLISIONS:
            raise ParameterError("thermostat_every", v, f"an integer >= 1 and <= "
                                 f"{MAX_COLLISIONS:.0e} (collisions between kicks)")
        return v

    @field_validator("andersen_fraction")
    @classmethod
    def _andersen_fraction(cls, v):
        if v is not None and not (math.isfinite(v) and 0.0 < v <= 1.0):
            raise ParameterError("andersen_fraction", v, "0 < f <= 1: (0, 1] (fraction "
                                 "of the particles re-drawn per kick)")
        return None if v is None else float(v)

    @field_validator("seed")
    @classmethod
    def _seed(cls, v):
        if not 0 <= v <= MAX_SEED:
            raise ParameterError("seed", v, "an integer >= 0 and <= 2^63 - 1")
        return v

    # ----------------------------------------------------------------- cross-field
    @model_validator(mode="after")
    def _cross(self):
        d = self.dim
        if (self.phi is None) == (self.density is None):
            raise ParameterError("phi/density", (self.phi, self.density),
                                 "exactly one of phi (packing fraction) and density "
                                 "(n sigma^D)")
        vd = unit_volume(d)
        if self.phi is not None and self.phi > MAX_PHI[d]:
            raise ParameterError("phi", self.phi, f"(0, {MAX_PHI[d]:g}] for dim = {d}")
        if self.density is not None and self.density * vd > MAX_PHI[d]:
            raise ParameterError("density", self.density,
                                 f"(0, {MAX_PHI[d] / vd:.6g}] for dim = {d} "
                                 f"(packing fraction <= {MAX_PHI[d]:g})")
        if self.thermostat is False and self.thermostat_every is not None:
            raise ParameterError("thermostat_every", self.thermostat_every,
                                 "only with a thermostat (thermostat = \"rescale\" or "
                                 "\"andersen\")")
        if self.thermostat == "andersen":
            if self.andersen_fraction is None:
                object.__setattr__(self, "andersen_fraction", DEFAULT_ANDERSEN_FRACTION)
        elif self.andersen_fraction is not None:
            raise ParameterError("andersen_fraction", self.andersen_fraction,
                                 "only for thermostat = \"andersen\"")
        if self.model == "extended":
            if self.steps is None:
                object.__setattr__(self, "steps", DEFAULT_STEPS)
        elif self.steps is not None:
            raise ParameterError("steps", self.steps, "only for model = 'extended' "
                                 "(leave it out for 'dry' and 'minimal')")
        if self.model == "dry":
            object.__setattr__(self, "eloss", None)
            object.__setattr__(self, "rcrit", None)
        else:
            for key in ("eloss", "rcrit"):
                if getattr(self, key) is None:
                    raise ParameterError(key, _MISSING, f"required for model = '{self.model}'")
        L = self.box_length
        source = f"n = {self.n} and {'phi' if self.phi is not None else 'density'}"
        if not L > 2.0:
            raise ParameterError("n", self.n, f"large enough that the box edge L = {L:.6g} "
                                 f"(from {source}) exceeds 2 sigma")
        if self.rcrit is not None and not L > 2.0 * self.rcrit:
            # the bridge does not fit the box: r_crit is what is out of range
            raise ParameterError("rcrit", self.rcrit, f"r_crit < L/2 = {L / 2:.6g}, half the "
                                 f"box edge from {source} (or more particles)")
        return self

    # ----------------------------------------------------------------- derived
    @property
    def packing_fraction(self) -> float:
        """Packing fraction phi (from ``phi`` or ``density``)."""
        return self.phi if self.phi is not None else self.density * unit_volume(self.dim)

    @property
    def number_density(self) -> float:
        """Reduced number density n sigma^D (from ``phi`` or ``density``)."""
        return self.density if self.density is not None else self.phi / unit_volume(self.dim)

    @property
    def box_length(self) -> float:
        """Edge L of the cubic periodic box, in sigma: L^D = N / (n sigma^D)."""
        return (self.n / self.number_density) ** (1.0 / self.dim)

    @property
    def thermostat_kind(self) -> str:
        """The thermostat by name: ``'none'``, ``'rescale'`` or ``'andersen'``."""
        return {False: "none", True: "rescale"}.get(self.thermostat, self.thermostat)

    # ----------------------------------------------------------------- serialisation
    def normalized(self, include_output: bool = True) -> dict:
        """The configuration as a plain dict: defaults filled in, ``None`` entries dropped.

        Parameters
        ----------
        include_output : bool
            Keep the ``output`` table (default ``True``).
        """
        d = self.model_dump(mode="python", exclude_none=True)
        if not include_output:
            d.pop("output", None)
        return d

    def config_hash(self, include_output: bool = False) -> str:
        """Stable SHA-256 (hex) of the normalised configuration, for sweeps and checkpoints.

        The hash covers the physics, the run length and the seed.  By default it leaves out
        the ``[output]`` table, so the same run written to another directory (or with another
        output cadence) keeps its hash.  Keys are sorted and floats written by ``repr``
        (shortest round-trip form), so the hash does not depend on key order in the file or
        on how a number was spelled (``1.0`` vs ``1``).

        Parameters
        ----------
        include_output : bool
            Include the ``[output]`` table.

        Returns
        -------
        str
            64 hexadecimal digits.
        """
        blob = json.dumps(self.normalized(include_output), sort_keys=True,
                          separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(blob.encode("utf-8")).hexdigest()

    def to_toml(self) -> str:
        """The normalised configuration as TOML text that :func:`parse_config` reads back.

        Returns
        -------
        str
        """
        d = self.normalized(include_output=True)
        tables = {k: d.pop(k) for k in list(d) if isinstance(d[k], dict)}
        lines = [f"{k} = {_toml_value(v)}" for k, v in d.items()]
        for name, table in tables.items():
            lines += ["", f"[{name}]"]
            lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
        return "\n".join(lines) + "\n"

    @classmethod
    def from_dict(cls, data: dict):
        """Validate a mapping (as parsed from TOML).

        Raises
        ------
        ConfigError
        """
        if not isinstance(data, dict):
            raise ConfigError("config", data, "a table (mapping) of keys")
        return cls.model_validate(data)


class RunConfig(GasConfig):
    """A complete, validated run of the event-driven simulation (``wetgas simulate``).

    Parameters
    ----------
    dim, n, phi, density, model, steps, eloss, rcrit, temperature, restitution, \
elastic_speed, thermostat, andersen_fraction, seed
        The gas and its thermostat: :class:`GasConfig`.
    thermostat_every : int, optional
        Collisions between kicks, ``>= 1`` (default N, the engine's): the rescaling
        kicks at every ``thermostat_every`` collisions, the Andersen kick at the
        engine's synchronisation points, so for ``'andersen'`` it sets the engine's
        ``chunk``.  A value equal to N is stored as ``None``, so configurations keep
        the hash they had before the key existed.
    warmup_collisions : int
        Collisions run before measuring, ``>= 0`` (default 0).
    collisions : int, optional
        Collisions in the measured part, ``> 0``.  Exactly one of ``collisions`` and
        ``time``.
    time : float, optional
        Duration of the measured part, ``> 0``, in the engine's time unit.
    output : OutputConfig
        The ``[output]`` table.

    Raises
    ------
    ConfigError
        Naming the key, the value and the allowed range.
    """

    warmup_collisions: int = 0
    collisions: int | None = None
    time: float | None = None
    output: OutputConfig = OutputConfig()

    @field_validator("time")
    @classmethod
    def _time(cls, v):
        if v is None:
            return v
        if not (math.isfinite(v) and v > 0):
            raise ParameterError("time", v, "a finite number > 0")
        return float(v)

    @field_validator("warmup_collisions")
    @classmethod
    def _warmup(cls, v):
        if not 0 <= v <= MAX_COLLISIONS:
            raise ParameterError("warmup_collisions", v, f"an integer >= 0 and <= "
                                 f"{MAX_COLLISIONS:.0e}")
        return v

    @field_validator("collisions")
    @classmethod
    def _collisions(cls, v):
        if v is not None and not 0 < v <= MAX_COLLISIONS:
            raise ParameterError("collisions", v, f"an integer > 0 and <= {MAX_COLLISIONS:.0e}")
        return v

    @model_validator(mode="after")
    def _run_length(self):
        if (self.collisions is None) == (self.time is None):
            raise ParameterError("collisions/time", (self.collisions, self.time),
                                 "exactly one of collisions and time")
        if self.thermostat_every == self.n:  # the engine's default
            object.__setattr__(self, "thermostat_every", None)
        return self

    def run_kwargs(self) -> dict:
        """Keyword arguments for :func:`wetgas.sim.quick.run_simulation` (plain values).

        ``phi`` is always the packing fraction (converted from ``density`` if that was
        given); entries that do not apply (``steps`` unless extended, ``eloss`` and
        ``rcrit`` for dry, the unused one of ``collisions`` / ``time``) are left out.

        Returns
        -------
        dict
        """
        d = self.normalized(include_output=False)
        d.pop("density", None)
        d["phi"] = self.packing_fraction
        return d


#: The integer keys of the ``[lyapunov]`` table: (lowest, highest, the allowed text).
_TABLE_RANGES = {
    **dict.fromkeys(("k", "reortho_every", "chunk"),
                    (1, MAX_COLLISIONS, f"an integer >= 1 and <= {MAX_COLLISIONS:.0e}")),
    "transient": (0, MAX_COLLISIONS,
                  f"an integer >= 0 and <= {MAX_COLLISIONS:.0e} (core collisions)"),
    "collisions": (1, MAX_COLLISIONS,
                   f"an integer > 0 and <= {MAX_COLLISIONS:.0e} (core collisions)"),
    "blocks": (2, MAX_BLOCKS, f"an integer >= 2 and <= {MAX_BLOCKS}"),
}


class LyapunovTable(_Model):
    """The ``[lyapunov]`` table of a :class:`LyapunovConfig`: the tangent-space run.

    Parameters
    ----------
    k : int, optional
        Tangent vectors, ``1 <= k <= 2 D N`` (default 2 D N, the full spectrum; D N
        suffice for h_KS).
    reortho_every : int, optional
        Core collisions between re-orthonormalisations, ``>= 1``, and between thermostat
        kicks.  Default: the interval adapts to the growth of the tangent vectors
        (:class:`~wetgas.tangent.spectrum.LyapunovRun`), and kicks come every
        ``max(1, N // 4)`` collisions.
    transient : int
        Core collisions run with the tangent vectors before measuring, ``>= 0``, so that
        they align with the Lyapunov directions.
    collisions : int
        Core collisions measured, ``>= blocks``.
    blocks : int
        Blocks for the error bars, ``2 <= blocks <= MAX_BLOCKS`` (default 10).
    chunk : int, optional
        Core collisions between the engine's synchronisation points, ``>= 1`` (default
        ``max(10 N, 10000)``).  Part of the trajectory's definition; a run can be
        checkpointed only at these points and at thermostat kicks.
    max_spread : float, optional
        Precision guard of the tangent driver, in nats, ``1 <= max_spread <= 36``
        (default 30): a re-orthonormalisation whose spread of ln|R_ii| exceeds it is
        undone and its segment replayed in halves.  Absent from the hash when not given.
    full_method : {'auto', 'halves', 'direct'}
        How the full spectrum (k = 2 D N) is computed
        (:func:`~wetgas.tangent.spectrum.lyapunov_spectrum`): ``'halves'`` carries D N
        vectors by the flow's linearisation and D N by its inverse transpose, ``'direct'``
        all 2 D N by the flow.  ``'auto'`` (default): the halves where they apply (the
        full spectrum, no thermostat), else direct.  ``'auto'`` is stored as ``None``,
        and so is ``'direct'`` where the halves do not apply (it is what ``'auto'``
        means there), so configurations keep the hash they had before the key existed.
    h_by_event : bool, optional
        Also split the KS entropy by event class (the summary's ``h_by_event``;
        docs/tangent.md, "Where h comes from").  ``false`` is stored as ``None``, so
        configurations without it keep their hash; the trajectory and the spectrum do
        not depend on it.
    """

    k: int | None = None
    reortho_every: int | None = None
    transient: int
    collisions: int
    blocks: int = 10
    chunk: int | None = None
    max_spread: float | None = None
    full_method: str | None = None
    h_by_event: bool | None = None

    @field_validator("h_by_event")
    @classmethod
    def _h_by_event(cls, v):
        return True if v else None

    @field_validator("full_method", mode="before")
    @classmethod
    def _full_method(cls, v):
        if v is None or v == "auto":
            return None
        if isinstance(v, str) and v in FULL_METHODS:
            return v
        raise ParameterError("lyapunov.full_method", v, "one of \"auto\" (default: the "
                             "halves where they apply), \"halves\", \"direct\"")

    @field_validator("max_spread")
    @classmethod
    def _max_spread(cls, v):
        if v is not None and not 1.0 <= v <= 36.0:  # NaN fails too
            raise ParameterError("lyapunov.max_spread", v, "a number of nats in [1, 36] "
                                 "(36 nats exhaust double precision)")
        return v

    @field_validator("k", "reortho_every", "chunk", "transient", "collisions", "blocks")
    @classmethod
    def _in_range(cls, v, info):
        lo, hi, allowed = _TABLE_RANGES[info.field_name]
        if v is not None and not lo <= v <= hi:
            raise ParameterError(f"lyapunov.{info.field_name}", v, allowed)
        return v


class LyapunovConfig(GasConfig):
    """A validated tangent-space run (``wetgas lyapunov``): the gas and ``[lyapunov]``.

    On disk::

        dim = 2
        n = 100
        density = 0.01         # or phi; exactly one
        model = "minimal"      # the engine's hysteretic square well
        eloss = 0.1
        rcrit = 1.1
        temperature = 1.0
        thermostat = "rescale" # optional: false | true | "none" | "rescale" | "andersen"
        seed = 1

        [lyapunov]
        transient = 20000      # core collisions before measuring
        collisions = 200000    # core collisions measured
        # k = 400, reortho_every = 25 (default adaptive), blocks = 10, chunk = 10000
        # full_method = "auto" (the halves where they apply; or "halves", "direct")

    Parameters
    ----------
    dim, n, phi, density, model, steps, eloss, rcrit, temperature, restitution, \
elastic_speed, thermostat, andersen_fraction, seed
        The gas and its thermostat: :class:`GasConfig`.
    thermostat_every : int, optional
        Collisions between kicks.  The tangent driver kicks at every
        re-orthonormalisation, so this is ``lyapunov.reortho_every``: given alone it
        sets it, given with a different ``lyapunov.reortho_every`` it is an error.
        Stored as ``None`` (the table carries the value); without either, a thermostat
        kicks every ``max(1, N // 4)`` collisions.
    lyapunov : LyapunovTable
        The ``[lyapunov]`` table; ``k`` and ``chunk`` are stored with their defaults
        filled in, so the hash does not depend on whether a default was spelt.

    Raises
    ------
    ConfigError
        Naming the key (dotted for the table, e.g. ``lyapunov.k``), the value and the
        allowed range.
    """

    lyapunov: LyapunovTable

    @model_validator(mode="after")
    def _tangent(self):
        lyap = self.lyapunov
        m = 2 * self.dim * self.n
        if lyap.k is not None and lyap.k > m:
            raise ParameterError("lyapunov.k", lyap.k, f"1 <= k <= 2 D N = {m}")
        if lyap.collisions < lyap.blocks:
            raise ParameterError("lyapunov.collisions", lyap.collisions,
                                 f">= lyapunov.blocks = {lyap.blocks}")
        every = lyap.reortho_every
        if self.thermostat_every is not None:
            if every is not None and every != self.thermostat_every:
                raise ParameterError("thermostat_every", self.thermostat_every,
                                     f"lyapunov.reortho_every = {every}, or left out (the "
                                     "tangent driver kicks at every re-orthonormalisation)")
            every = self.thermostat_every
            object.__setattr__(self, "thermostat_every", None)
        # the halves need the full spectrum and invertible maps; a thermostat's kick is
        # singular (the rescaling annihilates the kinetic-energy direction, Andersen's
        # re-draw the re-drawn velocities), so the inverse transpose does not exist
        why = (f"k = 2 D N = {m} (the halves carry the full spectrum)"
               if lyap.k not in (None, m) else
               "no thermostat (its kicks are singular: they annihilate tangent "
               "directions, so the inverse-transpose half does not exist)"
               if self.thermostat is not False else None)
        method = lyap.full_method
        if method == "halves" and why:
            raise ParameterError("lyapunov.full_method", "halves",
                                 f"\"direct\" or \"auto\", or {why}")
        fill = {"k": m if lyap.k is None else lyap.k, "reortho_every": every,
                "chunk": max(10 * self.n, 10000) if lyap.chunk is None else lyap.chunk,
                "full_method": None if method == "direct" and why else method}
        object.__setattr__(self, "lyapunov", lyap.model_copy(update=fill))
        return self

    @property
    def kick_every(self) -> int | None:
        """Collisions between thermostat kicks (``None`` without a thermostat)."""
        if self.thermostat is False:
            return None
        every = self.lyapunov.reortho_every
        return max(1, self.n // 4) if every is None else every


class TransportTable(_Model):
    """The ``[transport]`` table of a :class:`TransportConfig` (``wetgas transport``).

    Parameters
    ----------
    warmup : int
        Core collisions run before measuring, ``>= 0`` (default 0).
    collisions : int
        Core collisions measured, ``> 0``.
    sample_interval : float, optional
        Time between samples of the moments and positions, ``> 0`` (default: half the
        Enskog mean free time at T0 and the density).
    lags : int
        Lags per correlation curve, ``4 <= lags <= 10^4`` (default 200): the curves reach
        ``lags * sample_interval``.
    blocks : int
        Error blocks, ``2 <= blocks <= 10^5`` (default 10): the measurement is cut into
        ``blocks`` equal runs of ``collisions // blocks`` core collisions.
    fit_from : float
        Fit window ``[fit_from, 1] * t_max``, ``0 < fit_from < 1`` (default 0.5).
    chunk : int, optional
        Core collisions between the engine's synchronisation points (default
        ``min(max(10 N, 10000), 200000)``: one piece's event log stays ~30 MB).
    """

    warmup: int = 0
    collisions: int
    sample_interval: float | None = None
    lags: int = 200
    blocks: int = 10
    fit_from: float = 0.5
    chunk: int | None = None

    @field_validator("warmup", "collisions", "chunk", "lags", "blocks")
    @classmethod
    def _ints(cls, v, info):
        lo = {"warmup": 0, "lags": 4, "blocks": 2}.get(info.field_name, 1)
        hi = {"lags": 10**4, "blocks": MAX_BLOCKS}.get(info.field_name, MAX_COLLISIONS)
        if v is not None and not lo <= v <= hi:
            raise ParameterError(f"transport.{info.field_name}", v,
                                 f"an integer >= {lo} and <= {hi:.0e}")
        return v

    @field_validator("sample_interval")
    @classmethod
    def _interval(cls, v):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise ParameterError("transport.sample_interval", v, "a finite time > 0")
        return v

    @field_validator("fit_from")
    @classmethod
    def _fit_from(cls, v):
        if not 0.0 < v < 1.0:
            raise ParameterError("transport.fit_from", v, "a fraction in (0, 1)")
        return v


class TransportConfig(GasConfig):
    """A validated transport measurement (``wetgas transport``): the gas and ``[transport]``.

    On disk::

        dim = 3
        n = 500
        density = 0.5
        model = "dry"
        temperature = 1.0
        seed = 1

        [transport]
        warmup = 50000
        collisions = 4000000
        # sample_interval, lags = 200, blocks = 10, fit_from = 0.5, chunk

    Parameters
    ----------
    dim, n, phi, density, model, steps, eloss, rcrit, temperature, restitution, \
elastic_speed, thermostat, thermostat_every, andersen_fraction, seed
        The gas and its thermostat: :class:`GasConfig` (``thermostat_every`` defaults to
        N as in ``simulate``; a value equal to N is stored as ``None``).
    transport : TransportTable
        The ``[transport]`` table; ``chunk`` is stored with its default filled in.
    """

    transport: TransportTable

    @model_validator(mode="after")
    def _table(self):
        tr = self.transport
        if tr.collisions < tr.blocks:
            raise ParameterError("transport.collisions", tr.collisions,
                                 f">= transport.blocks = {tr.blocks}")
        if self.thermostat_every == self.n:
            object.__setattr__(self, "thermostat_every", None)
        fill = {"chunk": min(max(10 * self.n, 10000), 200000) if tr.chunk is None
                else tr.chunk}
        object.__setattr__(self, "transport", tr.model_copy(update=fill))
        return self


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)  # finite by validation; repr round-trips and is valid TOML
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string: JSON escapes are a subset of TOML's
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def parse_config(text: str) -> RunConfig:
    """Validate a configuration given as TOML text.

    Parameters
    ----------
    text : str
        TOML document.

    Returns
    -------
    RunConfig

    Raises
    ------
    ConfigError
        Invalid TOML (named ``toml``) or any invalid key or value.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("toml", str(exc), "a valid TOML document") from None
    return RunConfig.from_dict(data)


def read_toml(path: str | os.PathLike) -> dict:
    """The table of a UTF-8 TOML file; ConfigError (named ``toml``) if it is not one."""
    with open(path, "rb") as fh:
        raw = fh.read()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError("toml", os.fspath(path), "a UTF-8 encoded TOML file") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("toml", f"{os.fspath(path)}: {exc}", "a valid TOML document") \
            from None


def load_config(path: str | os.PathLike, *, kind: type[GasConfig] | None = None):
    """Read and validate a TOML run configuration file.

    Parameters
    ----------
    path : path-like
        The ``.toml`` file.
    kind : type, optional
        The configuration class (default :class:`RunConfig`; :class:`LyapunovConfig`
        for a tangent-space run).

    Returns
    -------
    RunConfig or LyapunovConfig

    Raises
    ------
    ConfigError
        As :func:`parse_config`; the message also names the file.
    FileNotFoundError
        If the file does not exist.
    """
    try:
        return (kind or RunConfig).from_dict(read_toml(path))
    except ConfigError as exc:
        exc.args = (f"{exc.args[0]} [in {os.fspath(path)}]",)
        raise
