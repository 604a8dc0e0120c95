"""Run one configured tangent-space measurement: the spectrum, the KS entropy, files, resume.

:func:`run_lyapunov` is the one function behind ``wetgas lyapunov`` (TOML file or flags)
and the Python API for a complete tangent run described by a
:class:`~wetgas.runs.config.LyapunovConfig`: the initial state
(:func:`~wetgas.sim.initial.random_state` from the configuration's seed), a
:class:`~wetgas.tangent.spectrum.LyapunovRun` advanced one piece at a time (a piece ends
at the engine's synchronisation points, every ``lyapunov.chunk`` collisions, and at
thermostat kicks; transient, then measurement), and the summary (:data:`SUMMARY_KEYS`): the
spectrum with block errors, the KS entropy per time, per core collision and per binary
encounter, checks (zero exponents, conjugate pairing, replay residuals) and the dilute
theory's prediction for the same gas in both pair measures.

Units: sigma = m = k_B = 1; exponents and frequencies in inverse engine time units
(sigma sqrt(m / k_B T_unit))^-1, ``eloss`` in the energy units of ``temperature``.

Files (``out=DIR``)
-------------------
``config.toml``
    the normalised configuration (what ``--resume`` reads back);
``checkpoint.ckpt.npz``
    :meth:`LyapunovRun.state_dict
    <wetgas.tangent.spectrum.LyapunovRun.state_dict>` (engine state,
    tangent vectors, block accumulators, counters, the Andersen
    generator) plus the driver's wall time, atomic and checksummed,
    keyed by the configuration hash; written at the first piece
    boundary after every ``checkpoint_seconds`` of wall time and/or
    ``checkpoint_every`` core collisions, on Ctrl-C and at the end;
``spectrum.csv``
    one row per exponent (descending): index, exponent, block error,
    and the exponent of every block;
``summary.json``
    the summary, written (atomically) last: its presence means the
    run is complete.

Restarts are bitwise
--------------------
Every checkpoint is taken at a piece boundary, where the run's whole state is what
:meth:`~wetgas.tangent.spectrum.LyapunovRun.state_dict` exports, so a run resumed from any
checkpoint (after Ctrl-C or ``kill -9``) ends bitwise identical to the uninterrupted one:
the same summary apart from ``wall_s`` and ``collisions_per_s``.  The checkpoint schedule
is not part of the run's definition (a boundary is a boundary), unlike ``simulate``'s.

Ctrl-C
------
In the main thread the first SIGINT stops the run at the end of the current piece,
writes a checkpoint there and raises :class:`~wetgas.runs.simulate.RunInterrupted`, whose
message says how to resume; a second one stops at once, keeping the last checkpoint (the
resumed run is still bitwise, it only repeats the pieces since).  Without an output
directory there is nothing to save, and the first SIGINT stops at once.  A ``progress``
callback that returns True or raises KeyboardInterrupt stops like the first Ctrl-C.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import platform
import time as _time
from pathlib import Path

import numpy as np

from wetgas.errors import ParameterError
from wetgas.io.atomic import atomic_write
from wetgas.io.checkpoint import (
    CheckpointCorruptError,
    CheckpointMismatchError,
    read_checkpoint,
    write_checkpoint,
)
from wetgas.io.text import dumps, to_jsonable
from wetgas.runs.config import ConfigError, LyapunovConfig, read_toml
from wetgas.runs.simulate import RunInterrupted, _catch_sigint, check_memory
from wetgas.sim.initial import random_state
from wetgas.tangent.spectrum import LyapunovRun

__all__ = ["run_lyapunov", "theory_prediction", "LyapunovFiles", "SUMMARY_KEYS",
           "ZERO_FRACTION", "DRIVER_FORMAT"]

#: Keys of the summary, in order (the names the issue fixed, then what the run was).
SUMMARY_KEYS = ("exponents", "errors", "ks_entropy", "ks_error", "lambda_max",
                "h_per_collision", "h_per_collision_error", "h_per_encounter",
                "h_per_encounter_error", "collision_frequency", "encounter_frequency",
                "zero_exponents", "pair_sum_max", "temperature_start", "temperature_end",
                "density", "collisions", "events", "wall_s", "collisions_per_s",
                "replay_mismatch", "full_method", "theory", "thermostat", "thermostat_every",
                "andersen_fraction", "config", "config_hash", "provenance",
                "h_by_event", "h_by_event_error", "h_by_event_check", "h_by_event_events")
#: Keys that depend on the wall clock (all others are bitwise reproducible).
WALL_KEYS = ("wall_s", "collisions_per_s")
#: An exponent with |lambda| < ZERO_FRACTION * lambda_max counts as a zero exponent.
ZERO_FRACTION = 0.02
#: Version of the driver entries stored beside the LyapunovRun state in a checkpoint.
DRIVER_FORMAT = 1
#: Bytes per entry of the tangent matrix (2 D N rows, k columns of doubles): the matrix
#: and the copies its QR makes, measured 3.5 - 4 times 8 bytes (D = 2, N = 400 and 800,
#: k = 2 D N: 83 and 290 MB).
BYTES_PER_TANGENT_ENTRY = 32
#: Bytes per core collision of the event log of one piece (``lyapunov.chunk`` of them):
#: 160 B per logged event, a wet gas logs about two per core collision.
BYTES_PER_LOGGED_COLLISION = 320


class RunFiles:
    """The file names of a run in its output directory: ``config.toml``, the checkpoint,
    the run's table (``TABLE``, as ``data``) and ``summary.json``.

    Parameters
    ----------
    directory : path-like
    """

    TABLE = "table.csv"

    def __init__(self, directory):
        self.dir = Path(directory)
        self.config = self.dir / "config.toml"
        self.checkpoint = self.dir / "checkpoint.ckpt.npz"
        self.data = self.dir / self.TABLE
        self.summary = self.dir / "summary.json"

    def previous_run(self) -> list[Path]:
        """Files of an earlier run present in the directory (empty for a fresh one)."""
        return [p for p in (self.config, self.checkpoint, self.data, self.summary)
                if p.exists()]


class LyapunovFiles(RunFiles):
    """The file names of a tangent run; its table is ``spectrum.csv``."""

    TABLE = "spectrum.csv"

    @property
    def spectrum(self) -> Path:
        return self.data


# -- configuration -> the tangent driver and the theory -----------------------------------
def _tangent_kwargs(config: LyapunovConfig) -> dict:
    """Arguments of LyapunovRun (all but the state) for a configuration."""
    lyap = config.lyapunov
    wet = config.model != "dry"
    return {"model": config.model, "eloss": config.eloss if wet else 0.0,
            "rcrit": config.rcrit if wet else 1.0, "collisions": lyap.collisions,
            "k": lyap.k, "reortho_every": lyap.reortho_every, "steps": config.steps or 1,
            "restitution": config.restitution, "blocks": lyap.blocks,
            "transient": lyap.transient,
            "thermostat": {False: False, True: "rescale"}.get(config.thermostat,
                                                             config.thermostat),
            "seed": config.seed, "andersen_fraction": config.andersen_fraction or 0.1,
            "elastic_speed": config.elastic_speed or 0.0, "chunk": lyap.chunk,
            "full_method": lyap.full_method,
            **({} if lyap.max_spread is None else {"max_spread": lyap.max_spread}),
            **({"h_by_event": True} if lyap.h_by_event else {})}


def theory_prediction(config: LyapunovConfig) -> dict:
    """The dilute theory's h_KS / (N nu) = -A ln(n sigma^D) + B for a configuration's gas.

    The engine's ``'minimal'`` is the hysteretic square well, so the theory's model is
    ``'squarewell'`` (its exact theory); ``'extended'`` runs as a K-step staircase whose
    v_crit converges as K^-2 and angles as K^-1 to the continuous ``'extended'`` used
    here; ``'dry'`` is E_loss/T = 0 (reported as model ``'dry'``).  E_loss/T uses the
    configured temperature T0 (the thermostat's target; a free-cooling run drifts away
    from it).  The theory's
    normalisation is per binary encounter: compare with ``h_per_encounter``.

    Returns
    -------
    dict
        ``paper``: the theory as the paper published it (``convention='paper'``: Maxwell
        pair measure and the paper's bound time, dimer cross-section and c_eps);
        ``flux``: the best estimate (``convention='best'``: pairs weighted by their
        relative speed as collisions are, and the corrected choices of
        docs/paper-notes.md); each ``{A, B, h_per_collision, P_bound, choices}``; and
        ``model``, ``eps`` (E_loss/T), ``r_crit``, ``density``.
    """
    from wetgas.theory.kse import kse_coefficients

    wet = config.model != "dry"
    model = "extended" if config.model == "extended" else "squarewell"
    eps = config.eloss / config.temperature if wet else 0.0
    rcrit = config.rcrit if wet else 1.0
    n = config.number_density
    out = {"model": model if wet else "dry", "eps": eps, "r_crit": rcrit, "density": n}
    for key, convention in (("paper", "paper"), ("flux", "best")):
        res = kse_coefficients(config.dim, eps, rcrit, model=model, convention=convention)
        a, b = float(res.A), float(res.B)
        out[key] = {"A": a, "B": b, "h_per_collision": -a * math.log(n) + b,
                    "P_bound": float(res.P_bound), "choices": res.choices}
    return out


def _provenance() -> dict:
    import numba

    import wetgas

    return {"wetgas_version": wetgas.__version__, "numba_version": numba.__version__,
            "numpy_version": np.__version__, "python_version": platform.python_version()}


def _summary(result, config: LyapunovConfig, wall_s: float, run_collisions: int) -> dict:
    """The summary dict (JSON-able: non-finite numbers are None) of a finished run."""
    lam = np.asarray(result.exponents, dtype=float)
    finite = lam[np.isfinite(lam)]
    lam_max = float(lam[0])
    zero = int(np.sum(np.abs(finite) < ZERO_FRACTION * lam_max)) if lam_max > 0 else None
    full = lam.size == 2 * config.dim * config.n
    # the conjugate pairing holds for the symplectic (NVE, elastic) dynamics only; a
    # thermostat's kicks annihilate directions (-inf exponents) and break it
    pair = (float(np.max(np.abs(result.pair_sums()))) if full and not config.thermostat
            else None)
    summary = {
        "exponents": lam.tolist(), "errors": np.asarray(result.errors).tolist(),
        "ks_entropy": result.ks_entropy, "ks_error": result.ks_error,
        "lambda_max": lam_max,
        "h_per_collision": result.h_per_collision,
        "h_per_collision_error": result.h_per_collision_error,
        "h_per_encounter": result.h_per_encounter,
        "h_per_encounter_error": result.h_per_encounter_error,
        "collision_frequency": result.collision_frequency,
        "encounter_frequency": result.encounter_frequency,
        "zero_exponents": zero, "pair_sum_max": pair,
        "temperature_start": result.temperature[0], "temperature_end": result.temperature[1],
        "density": result.density, "collisions": result.collisions, "events": result.events,
        "wall_s": wall_s, "collisions_per_s": run_collisions / wall_s if wall_s > 0 else None,
        "replay_mismatch": list(result.replay_mismatch),
        "full_method": result.full_method,
        "theory": theory_prediction(config),
        "thermostat": config.thermostat_kind, "thermostat_every": config.kick_every,
        "andersen_fraction": config.andersen_fraction,
        "config": config.normalized(), "config_hash": config.config_hash(),
        "provenance": _provenance(),
        # lyapunov.h_by_event: ks_entropy split by event class (None when not asked for)
        "h_by_event": result.h_by_event, "h_by_event_error": result.h_by_event_error,
        "h_by_event_check": result.h_by_event_check,
        "h_by_event_events": result.h_by_event_events,
    }
    assert tuple(summary) == SUMMARY_KEYS
    return to_jsonable(summary)


def _spectrum_csv(result) -> bytes:
    blocks = np.asarray(result.block_exponents)
    head = ["index", "exponent", "error"] + [f"block_{b}" for b in range(blocks.shape[0])]
    rows = [",".join(head)]
    for i, (lam, err) in enumerate(zip(result.exponents, result.errors, strict=True)):
        rows.append(",".join([str(i + 1), repr(float(lam)), repr(float(err))]
                             + [repr(float(x)) for x in blocks[:, i]]))
    return ("\n".join(rows) + "\n").encode("ascii")


# -- resume --------------------------------------------------------------------------------
def _differences(files, config, kind: str = "tangent") -> str:
    """'key: a in the run, b given' for every key where DIR/config.toml differs
    (``files.config`` is read as a configuration of ``config``'s class, a ``kind`` run)."""
    try:
        old = type(config).from_dict(read_toml(files.config)).normalized()
    except OSError:
        return "its config.toml is missing or unreadable"
    except ConfigError as exc:
        return f"its config.toml is not a {kind} run's: {exc.name}: {exc.allowed}"

    def flat(d, prefix=""):
        out = {}
        for k, v in d.items():
            out.update(flat(v, f"{prefix}{k}.") if isinstance(v, dict) else
                       {prefix + k: v})
        return out

    a, b = flat(old), flat(config.normalized())
    diff = [f"{k}: {a.get(k, '(unset)')!r} in the run, {b.get(k, '(unset)')!r} given"
            for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
    return "; ".join(diff) or "config.toml agrees, the checkpoint does not"


def _load(files: LyapunovFiles, config: LyapunovConfig, kwargs: dict):
    """(LyapunovRun, wall seconds spent before) from the run's checkpoint."""
    try:
        d = read_checkpoint(files.checkpoint, expect_config_hash=config.config_hash(),
                            as_arrays=True)
    except CheckpointMismatchError:
        raise ParameterError("config", os.fspath(files.dir), "the configuration of the run "
                             f"in that directory ({_differences(files, config)})") from None
    except CheckpointCorruptError as exc:
        exc.args = (f"{exc.args[0]}. Move the damaged file away and resume again to run "
                    f"the run from the beginning in {files.dir} (its config.toml is kept), "
                    "or start it again in another directory",)
        raise
    if d.get("driver.format") != DRIVER_FORMAT:
        raise ParameterError("resume", os.fspath(files.checkpoint),
                             "a checkpoint written by wetgas.runs.lyapunov.run_lyapunov")
    wall = float(d.pop("driver.wall_s"))
    d.pop("driver.format")
    return LyapunovRun.from_state_dict(d, **kwargs), wall


# -- the run -------------------------------------------------------------------------------
def _discarding_failed_starts(fn):
    """A fresh run that fails before its first checkpoint removes what it created (its
    config.toml, the directory if it made it), so the corrected command -- or its
    ``--resume`` -- is not refused; Ctrl-C keeps them (resume starts from the beginning)."""

    @functools.wraps(fn)
    def wrapper(config, *, out=None, resume: bool = False, **kwargs):
        files = None if out is None else LyapunovFiles(out)
        fresh = files is not None and not (resume and files.checkpoint.exists())
        before = set(files.previous_run()) if fresh else set()
        made_dir = fresh and not files.dir.exists()
        try:
            return fn(config, out=out, resume=resume, **kwargs)
        except Exception:
            if fresh and files.dir.is_dir() and not files.checkpoint.exists():
                for p in files.previous_run():
                    if p not in before:
                        with contextlib.suppress(OSError):
                            p.unlink()
                if made_dir:
                    with contextlib.suppress(OSError):
                        files.dir.rmdir()  # only if empty
            raise

    return wrapper


def run_files(cls, out, resume, checkpoint_seconds, checkpoint_every):
    """Check a run's output arguments and return its files (``cls(out)``, None without
    ``out``): the checkpoint cadence, ``--resume`` with a directory, ``out`` no file."""
    if checkpoint_seconds is not None and not (
            isinstance(checkpoint_seconds, int | float) and checkpoint_seconds > 0):
        raise ParameterError("checkpoint_seconds", checkpoint_seconds,
                             "a number of seconds > 0, or None")
    if checkpoint_every is not None and (
            isinstance(checkpoint_every, bool) or not isinstance(checkpoint_every, int)
            or checkpoint_every < 1):
        raise ParameterError("checkpoint_every", checkpoint_every,
                             "an integer >= 1 (core collisions), or None")
    if resume and out is None:
        raise ParameterError("out", None, "the directory of the run to resume")
    files = None if out is None else cls(out)
    if files is not None and files.dir.exists() and not files.dir.is_dir():
        raise ParameterError("out", os.fspath(files.dir), "a directory (this is a file)")
    return files


def check_tangent_memory(config: LyapunovConfig) -> None:
    """Refuse a run whose engine, tangent vectors (2 D N x k) and one piece's event log
    would not fit this machine's memory (:func:`~wetgas.runs.simulate.check_memory`),
    before anything is allocated."""
    lyap = config.lyapunov
    check_memory(config.n, BYTES_PER_TANGENT_ENTRY * 2 * config.dim * config.n * lyap.k
                 + BYTES_PER_LOGGED_COLLISION * lyap.chunk,
                 extra_key=("lyapunov.k", lyap.k),
                 what=f"a tangent run with k = {lyap.k} vectors of 2 D N = "
                      f"{2 * config.dim * config.n} entries")


@_discarding_failed_starts
def run_lyapunov(config: LyapunovConfig, *, out=None, progress=None, resume: bool = False,
                 checkpoint_seconds: float | None = 60.0,
                 checkpoint_every: int | None = None, catch_sigint: bool = True) -> dict:
    """Measure the Lyapunov spectrum and KS entropy of the gas a configuration describes.

    Parameters
    ----------
    config : LyapunovConfig
        The validated run (:func:`~wetgas.runs.config.load_config` with
        ``kind=LyapunovConfig``, or :meth:`~wetgas.runs.config.GasConfig.from_dict`).
    out : path-like, optional
        Output directory for the files listed in the module docstring (none without it).
    progress : callable, optional
        Called as ``progress(info)`` at the start, after every piece and, within a
        piece, after every re-orthonormalisation (a piece of a large spectrum takes
        many seconds), ``info`` a dict: ``phase`` ('transient', 'measure', 'done'),
        ``collisions`` (core collisions so far, transient included),
        ``target_collisions``, ``done`` and ``total`` (core collisions of the phase: of
        the transient, or measured of the summary's ``collisions``), ``fraction`` (in
        [0, 1]), ``wall_s`` (seconds since this call began), ``eta_s`` (estimated
        seconds left, or None), ``boundary`` (False within a piece), ``temperature``
        (at the last piece boundary).
        Returning True or raising KeyboardInterrupt stops the run cleanly as Ctrl-C
        does, at the next piece boundary.
    resume : bool
        Continue the run in ``out`` from its checkpoint (its configuration hash must be
        ``config.config_hash()``; otherwise a ParameterError names the keys that
        differ); it ends bitwise identical to an uninterrupted run.  Resuming a
        finished run only rewrites its summary.  Without a checkpoint the run starts
        from the beginning.
    checkpoint_seconds : float or None
        Wall seconds between checkpoints (default 60; None: not by time).
    checkpoint_every : int, optional
        Core collisions between checkpoints (each at the first piece boundary after).
    catch_sigint : bool
        Handle Ctrl-C as described in the module docstring (main thread only, and only
        if SIGINT has Python's default handler).

    Returns
    -------
    dict
        The summary, keys :data:`SUMMARY_KEYS`, JSON-able (non-finite numbers, such as
        the -inf exponents a thermostat's kicks leave, are None): ``exponents``
        (descending) and their block ``errors``; ``ks_entropy`` (sum of the positive
        exponents, per time) and ``ks_error``; ``lambda_max``; ``h_per_collision`` =
        h_KS / (N nu) with nu = 2 core collisions / (N time), and ``h_per_encounter``
        = h_KS / (N nu_enc) (dry: every collision; wet: captures only, the theory's
        normalisation), each with its block error; both frequencies; ``zero_exponents``
        (how many |lambda| < :data:`ZERO_FRACTION` lambda_max); ``pair_sum_max`` (max
        |lambda_i + lambda_{2DN+1-i}|, None with a thermostat or k < 2 D N);
        ``temperature_start``/``_end`` of the measurement; ``density`` (n sigma^D);
        ``collisions`` and ``events`` measured; ``wall_s`` and ``collisions_per_s``
        (every collision run, transient included, over all sessions of the run);
        ``replay_mismatch`` (velocity, normal, radius residuals of the replay: round-off);
        ``full_method`` (how the spectrum was computed: 'halves' or 'direct', also for
        k < 2 D N; a run resumed from a checkpoint older than the halves is 'direct');
        ``theory`` (:func:`theory_prediction`); the thermostat (``thermostat``,
        ``thermostat_every``: collisions between kicks, ``andersen_fraction``);
        ``config`` (normalised), ``config_hash`` and ``provenance`` (versions);
        with ``lyapunov.h_by_event``, ``h_by_event`` ({class: part of ks_entropy}, same
        units, the parts summing to it), ``h_by_event_error`` (block errors) and
        ``h_by_event_check`` (``residual``, ``max_qr_mismatch``) and ``h_by_event_events``
        (measured events per class), else None.

    Raises
    ------
    RunInterrupted
        After Ctrl-C (or a stop asked for by ``progress``), once the checkpoint is
        written.
    ParameterError
        Bad input, naming it: ``config``, ``out`` (a file; a previous run there without
        ``resume``; missing for ``resume``), ``checkpoint_seconds``,
        ``checkpoint_every``, a configuration that differs from the checkpointed
        run's, ``n`` or ``lyapunov.k`` (more than the machine's available memory holds),
        and the errors of the initialiser and the engine.  Nothing is written before the
        run has been built, and a fresh run that fails before its first checkpoint
        removes what it wrote.
    CheckpointCorruptError
        On resume: a damaged checkpoint (the message says what to do).
    """
    if not isinstance(config, LyapunovConfig):
        raise ParameterError("config", type(config).__name__, "a LyapunovConfig "
                             "(wetgas.runs.config.LyapunovConfig.from_dict / load_config)")
    files = run_files(LyapunovFiles, out, resume, checkpoint_seconds, checkpoint_every)
    kwargs = _tangent_kwargs(config)
    check_tangent_memory(config)
    wall_before = 0.0
    if resume and files.checkpoint.exists():
        run, wall_before = _load(files, config, kwargs)
    else:
        if files is not None and not resume and files.previous_run():
            raise ParameterError("out", os.fspath(files.dir), "a directory without a "
                                 "previous run: resume it (--resume) or choose another")
        if resume and files.config.exists():  # a run stopped before its first checkpoint
            diff = _differences(files, config)
            if not diff.startswith("config.toml agrees"):
                raise ParameterError("config", os.fspath(files.dir), "the configuration "
                                     f"of the run in that directory ({diff})")
        state = random_state(config.dim, config.n, config.packing_fraction,
                             temperature=config.temperature, seed=config.seed,
                             rcrit=config.rcrit if config.model != "dry" else 1.0)
        run = LyapunovRun(state, **kwargs)
        if files is not None:  # only now: bad input has had its chance to fail
            files.dir.mkdir(parents=True, exist_ok=True)
            with atomic_write(files.config) as fh:
                fh.write(config.to_toml().encode("utf-8"))
    w0 = _time.perf_counter()

    def wall():
        return wall_before + _time.perf_counter() - w0

    def checkpoint():
        if files is not None:
            d = run.state_dict()
            d["driver.format"] = DRIVER_FORMAT
            d["driver.wall_s"] = wall()
            write_checkpoint(files.checkpoint, d, config=config)

    total = run.collisions_total
    start_done = run.collisions_done
    stop = []

    def report(done=None):
        if progress is None:
            return
        boundary = done is None
        done = run.collisions_done if boundary else done
        f = done / total
        w = _time.perf_counter() - w0
        eta = w * (1.0 - f) / (f - start_done / total) if done > start_done else None
        phase = run.phase if boundary else (
            "transient" if done < run.transient else "measure")
        meas = phase != "transient"
        info = {"phase": phase, "collisions": done, "target_collisions": total,
                "done": done - run.transient if meas else done,
                "total": run.collisions if meas else run.transient,
                "fraction": f, "wall_s": w, "eta_s": eta, "boundary": boundary,
                "temperature": run.state.temperature()}
        try:
            if progress(info):
                stop.append("progress")
        except KeyboardInterrupt:
            stop.append("progress")

    def interrupted():
        done = run.collisions_done
        if files is None:
            msg = (f"interrupted at core collision {done} of {total} ({run.phase}); no "
                   "output directory, so nothing was saved")
            return RunInterrupted(msg, None, done, run.phase, True)
        checkpoint()
        msg = (f"interrupted at core collision {done} of {total} ({run.phase}); checkpoint "
               f"written to {files.checkpoint}. Resume with: wetgas lyapunov --out "
               f"{files.dir} --resume  (Python: run_lyapunov(config, out=..., "
               "resume=True))")
        return RunInterrupted(msg, files.checkpoint, done, run.phase, True)

    last_t, last_c = _time.perf_counter(), run.collisions_done
    report()  # at once: the first piece of a large spectrum takes many seconds
    with _catch_sigint(catch_sigint, at_once=files is None) as sigint:
        while not run.finished:
            if stop or (sigint is not None and sigint.presses):
                raise interrupted()
            if sigint is not None:
                sigint.in_run = True
            try:
                run.advance(1, progress=report)  # exactly one piece
            except KeyboardInterrupt:
                if files is None:  # nothing to save: the first Ctrl-C stops at once
                    raise interrupted() from None
                # within a piece (a second Ctrl-C, or SIGINT not ours): the run's state
                # is half-updated, so no checkpoint; the last one stays valid
                kept = None if files is None or not files.checkpoint.exists() else \
                    files.checkpoint
                msg = "stopped at once, within a piece, without a checkpoint"
                if kept is not None:
                    msg += (f"; the last one, {kept}, is kept. Resume with: wetgas lyapunov "
                            f"--out {files.dir} --resume (bitwise: only the pieces since "
                            "that checkpoint are run again)")
                elif files is not None:
                    msg += (f"; wetgas lyapunov --out {files.dir} --resume starts the run "
                            "from the beginning")
                raise RunInterrupted(msg, kept, run.collisions_done, run.phase, True) \
                    from None
            finally:
                if sigint is not None:
                    sigint.in_run = False
            report()
            due_t = (checkpoint_seconds is not None
                     and _time.perf_counter() - last_t >= checkpoint_seconds)
            due_c = (checkpoint_every is not None
                     and run.collisions_done - last_c >= checkpoint_every)
            if files is not None and not run.finished and (due_t or due_c):
                checkpoint()
                last_t, last_c = _time.perf_counter(), run.collisions_done
    result = run.result()
    summary = _summary(result, config, wall(), run.collisions_done)
    if files is not None:
        checkpoint()
        with atomic_write(files.spectrum) as fh:
            fh.write(_spectrum_csv(result))
        with atomic_write(files.summary) as fh:
            fh.write((dumps(summary) + "\n").encode("utf-8"))
    report()
    return summary
