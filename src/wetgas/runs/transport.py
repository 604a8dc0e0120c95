"""Run one configured transport measurement: D, eta, zeta, kappa, files, resume.

:func:`run_transport` is the one function behind ``wetgas transport`` (TOML file or
flags) and the Python API for a complete measurement described by a
:class:`~wetgas.runs.config.TransportConfig`: the initial state
(:func:`~wetgas.sim.initial.random_state` from the seed), the engine with its event log,
a warm-up, then a :class:`~wetgas.analysis.transport.TransportMeter` advanced piece by
piece, and the summary (:data:`SUMMARY_KEYS`) with the Enskog values beside.

Units: sigma = m = k_B = 1, the engine's time unit; the coefficients are those of the
run's temperature (the Enskog values are evaluated at the measured mean T).

Files (``out=DIR``)
-------------------
* ``config.toml``: the normalised configuration (what ``--resume`` reads back);
* ``checkpoint.ckpt.npz``: the engine state and (while measuring) the meter's
  :meth:`~wetgas.analysis.transport.TransportMeter.state_dict`, atomic and checksummed,
  keyed by the configuration hash, written at the first piece boundary after
  ``checkpoint_seconds`` of wall time and/or ``checkpoint_every`` core collisions, on
  Ctrl-C and at the end;
* ``curves.csv``: lag time, MSD, D_gk(t), and the Einstein–Helfand curves
  <Delta G^2>/(2 V T [T]) of shear, bulk and heat;
* ``summary.json``: the summary, written last: its presence means the run is done.

Restarts are bitwise: every checkpoint is taken at a piece boundary (a synchronisation
point of the engine), where the engine state and the meter's arrays are the whole state
of the run.  Ctrl-C behaves as for ``wetgas lyapunov`` (checkpoint, then
:class:`~wetgas.runs.simulate.RunInterrupted`).
"""

from __future__ import annotations

import math
import os
import time as _time
from pathlib import Path

import numpy as np

from wetgas.analysis.transport import YEH_HUMMER_XI, TransportMeter, piece_end
from wetgas.errors import ParameterError
from wetgas.io.atomic import atomic_write
from wetgas.io.checkpoint import CheckpointMismatchError, read_checkpoint, write_checkpoint
from wetgas.io.text import dumps, to_jsonable
from wetgas.runs.config import TransportConfig
from wetgas.runs.lyapunov import RunFiles, _differences, _provenance, run_files
from wetgas.runs.simulate import RunInterrupted, _catch_sigint, _engine_kwargs, check_memory
from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state
from wetgas.sim.observables import cluster_sizes, contact_value, packing_fraction
from wetgas.sim.state import SimState
from wetgas.theory.transport import enskog

__all__ = ["run_transport", "TransportFiles", "SUMMARY_KEYS", "DRIVER_FORMAT",
           "summary_from_result"]

#: Keys of the summary, in order.
SUMMARY_KEYS = (
    "self_diffusion", "self_diffusion_error", "self_diffusion_gk", "self_diffusion_gk_error",
    "self_diffusion_infinite_n", "self_diffusion_infinite_n_error",
    "shear_viscosity", "shear_viscosity_error", "bulk_viscosity", "bulk_viscosity_error",
    "thermal_conductivity", "thermal_conductivity_error",
    "pressure", "compressibility_factor",
    "enskog_self_diffusion", "enskog_shear_viscosity", "enskog_bulk_viscosity",
    "enskog_thermal_conductivity", "enskog_compressibility_factor",
    "self_diffusion_enskog_ratio", "shear_viscosity_enskog_ratio",
    "bulk_viscosity_enskog_ratio", "thermal_conductivity_enskog_ratio",
    "temperature", "density", "box_length", "fit_window", "blocks", "time",
    "collisions", "events", "wall_s", "collisions_per_s", "replay_mismatch",
    "bound_pairs", "largest_cluster_fraction",
    "thermostat", "thermostat_every", "andersen_fraction", "notes",
    "config", "config_hash", "provenance")
#: Keys that depend on the wall clock.
WALL_KEYS = ("wall_s", "collisions_per_s")
#: A largest bridge cluster above this fraction of N makes the summary warn: the gas is
#: aggregating, not a homogeneous state whose transport coefficients exist.
CLUSTER_WARNING = 0.1
#: Version of the driver entries in a checkpoint.
DRIVER_FORMAT = 1


class TransportFiles(RunFiles):
    """The file names of a transport run; its table is ``curves.csv``."""

    TABLE = "curves.csv"

    @property
    def curves(self) -> Path:
        return self.data


def _sim_kwargs(config: TransportConfig) -> dict:
    return {**_engine_kwargs(config), "chunk": config.transport.chunk, "log_events": True}


def _meter_kwargs(config: TransportConfig) -> dict:
    tr = config.transport
    return {"sample_interval": tr.sample_interval, "lags": tr.lags,
            "block_collisions": tr.collisions // tr.blocks, "fit_from": tr.fit_from}


def _ratio(a, b):
    return a / b if (a is not None and b and math.isfinite(a)) else None


def summary_from_result(result, dim: int, n: int, volume: float) -> dict:
    """The physics part of a summary (measured values, Yeh–Hummer D_inf, Enskog, ratios)
    from a :class:`~wetgas.analysis.transport.TransportResult`."""
    T, dens = result.temperature, result.density
    ens = enskog(dim, dens, contact_value(dim, packing_fraction(dim, dens)), T)
    L = volume ** (1.0 / dim)
    d_inf = d_inf_err = None
    notes = []
    if dim == 3 and math.isfinite(result.shear_viscosity) and result.shear_viscosity > 0:
        corr = YEH_HUMMER_XI * T / (6.0 * math.pi * result.shear_viscosity * L)
        d_inf = result.self_diffusion + corr
        if result.self_diffusion_error is not None and result.shear_viscosity_error:
            d_inf_err = math.hypot(result.self_diffusion_error,
                                   corr * result.shear_viscosity_error
                                   / result.shear_viscosity)
    elif dim == 2:
        notes.append("D = 2: no finite-size correction; the velocity autocorrelation's "
                     "t^-1 tail makes D grow as ln t (and ln L): self_diffusion is the "
                     "value over the fit window of this box")
    return {
        "self_diffusion": result.self_diffusion,
        "self_diffusion_error": result.self_diffusion_error,
        "self_diffusion_gk": result.self_diffusion_gk,
        "self_diffusion_gk_error": result.self_diffusion_gk_error,
        "self_diffusion_infinite_n": d_inf, "self_diffusion_infinite_n_error": d_inf_err,
        "shear_viscosity": result.shear_viscosity,
        "shear_viscosity_error": result.shear_viscosity_error,
        "bulk_viscosity": result.bulk_viscosity,
        "bulk_viscosity_error": result.bulk_viscosity_error,
        "thermal_conductivity": result.thermal_conductivity,
        "thermal_conductivity_error": result.thermal_conductivity_error,
        "pressure": result.pressure,
        # 1 + collisional virial / (n T): the ideal part exactly 1; the zero-momentum
        # box's kinetic pressure is (N - 1) T / V, which would read 1 - 1/N here
        "compressibility_factor": 1.0 + (result.pressure - result.pressure_kinetic)
        / (dens * T),
        "enskog_self_diffusion": ens["self_diffusion"],
        "enskog_shear_viscosity": ens["shear_viscosity"],
        "enskog_bulk_viscosity": ens["bulk_viscosity"],
        "enskog_thermal_conductivity": ens["thermal_conductivity"],
        "enskog_compressibility_factor": ens["compressibility_factor"],
        "self_diffusion_enskog_ratio": _ratio(result.self_diffusion, ens["self_diffusion"]),
        "shear_viscosity_enskog_ratio": _ratio(result.shear_viscosity,
                                               ens["shear_viscosity"]),
        "bulk_viscosity_enskog_ratio": _ratio(result.bulk_viscosity, ens["bulk_viscosity"]),
        "thermal_conductivity_enskog_ratio": _ratio(result.thermal_conductivity,
                                                    ens["thermal_conductivity"]),
        "temperature": T, "density": dens, "box_length": L,
        "fit_window": list(result.fit_window), "blocks": result.blocks, "time": result.time,
        "collisions": result.collisions, "events": result.events,
        "replay_mismatch": list(result.replay_mismatch), "notes": notes,
    }


def _summary(result, config: TransportConfig, wall_s: float, run_collisions: int,
             state: SimState) -> dict:
    phys = summary_from_result(result, config.dim, config.n,
                               config.box_length ** config.dim)
    big = int(cluster_sizes(state.bonds, state.n)[0]) / state.n
    phys["bound_pairs"] = int(len(state.bonds))
    phys["largest_cluster_fraction"] = big
    if big > CLUSTER_WARNING:
        phys["notes"].append(f"the largest bridge cluster holds {big:.0%} of the "
                             "particles at the end: the gas aggregates, and the "
                             "coefficients of an inhomogeneous, clustering state mean "
                             "nothing (lower E_loss/T or the density)")
    if config.model != "dry":
        phys["notes"].append("wet gas: the enskog_* values are those of dry hard spheres "
                             "at the same density and T (a reference, not a theory of "
                             "the wet gas: see wetgas theory transport)")
    if config.thermostat:
        phys["notes"].append(f"thermostat '{config.thermostat_kind}': the coefficients "
                             "are those of the thermostatted steady state (the kicks "
                             "change the velocities, not the moments)")
    phys.update({"wall_s": wall_s,
                 "collisions_per_s": run_collisions / wall_s if wall_s > 0 else None,
                 "thermostat": config.thermostat_kind,
                 "thermostat_every": (config.thermostat_every or config.n)
                 if config.thermostat else None,
                 "andersen_fraction": config.andersen_fraction,
                 "config": config.normalized(), "config_hash": config.config_hash(),
                 "provenance": _provenance()})
    summary = {k: phys[k] for k in SUMMARY_KEYS}
    return to_jsonable(summary)


def _curves_csv(result) -> bytes:
    c = result.curves
    keys = ("lag_time", "msd", "gk", "shear", "bulk", "heat")
    rows = [",".join(keys)]
    for k in range(len(c["lag_time"])):
        rows.append(",".join(repr(float(c[key][k])) if len(c[key]) else "nan"
                             for key in keys))
    return ("\n".join(rows) + "\n").encode("ascii")


def run_transport(config: TransportConfig, *, out=None, progress=None, resume: bool = False,
                  checkpoint_seconds: float | None = 60.0,
                  checkpoint_every: int | None = None, catch_sigint: bool = True) -> dict:
    """Measure the transport coefficients of the gas a configuration describes.

    Parameters
    ----------
    config : TransportConfig
    out : path-like, optional
        Output directory (module docstring); nothing is written without it.
    progress : callable, optional
        ``progress(info)`` after every piece: ``phase`` ('warmup', 'measure'),
        ``collisions`` (warm-up included), ``target_collisions``, ``fraction``,
        ``wall_s``, ``eta_s``, ``temperature``.  Returning True stops as Ctrl-C does.
    resume : bool
        Continue the run in ``out`` from its checkpoint (bitwise).
    checkpoint_seconds : float or None
        Wall seconds between checkpoints (default 60).
    checkpoint_every : int, optional
        Core collisions between checkpoints.
    catch_sigint : bool
        Handle Ctrl-C (main thread only).

    Returns
    -------
    dict
        The summary, keys :data:`SUMMARY_KEYS`, JSON-able: every coefficient with its
        block ``_error`` (None with fewer than two complete blocks), the Yeh–Hummer
        ``self_diffusion_infinite_n`` (D = 3: D_N + 2.837297 T / (6 pi eta L); None in
        2-D, see ``notes``), the pressure from the moments and its compressibility
        factor 1 + W / (D N T) (W the collisional virial; the measured p / (n T) of the
        zero-momentum box is that minus 1/N),
        the first-Sonine Enskog values and the measured / Enskog ratios, the
        run's T, density, box length, fit window, blocks, time, counts, replay residuals,
        ``bound_pairs`` and ``largest_cluster_fraction`` at the end (a note warns above
        ``CLUSTER_WARNING``: an aggregating gas has no transport coefficients),
        thermostat, configuration and provenance.

    Raises
    ------
    RunInterrupted, ParameterError, CheckpointCorruptError
        As :func:`wetgas.runs.lyapunov.run_lyapunov`.
    """
    if not isinstance(config, TransportConfig):
        raise ParameterError("config", type(config).__name__, "a TransportConfig")
    files = run_files(TransportFiles, out, resume, checkpoint_seconds, checkpoint_every)
    check_memory(config.n)
    tr = config.transport
    kw = _sim_kwargs(config)
    wall_before = 0.0
    meter = None
    if resume and files.checkpoint.exists():
        try:
            d = read_checkpoint(files.checkpoint, expect_config_hash=config.config_hash(),
                                as_arrays=True)
        except CheckpointMismatchError:
            diff = _differences(files, config, "transport")
            raise ParameterError("config", os.fspath(files.dir), "the configuration of the "
                                 f"run in that directory ({diff})") from None
        if d.get("driver.format") != DRIVER_FORMAT:
            raise ParameterError("resume", os.fspath(files.checkpoint),
                                 "a checkpoint written by wetgas.runs.transport")
        wall_before = float(d["driver.wall_s"])
        start_c = int(d["driver.start_collisions"])
        if "meter.json" in d:
            meter = TransportMeter.from_state_dict(d, **{k: v for k, v in kw.items()
                                                         if k != "log_events"})
            sim = meter.sim
        else:
            state = SimState.from_arrays({k[6:]: d[k] for k in d if k.startswith("state.")})
            sim = Simulation(state, **kw)
    else:
        if files is not None and not resume and files.previous_run():
            raise ParameterError("out", os.fspath(files.dir), "a directory without a "
                                 "previous run: resume it (--resume) or choose another")
        state = random_state(config.dim, config.n, config.packing_fraction,
                             temperature=config.temperature, seed=config.seed,
                             rcrit=config.rcrit if config.model != "dry" else 1.0)
        sim = Simulation(state, **kw)
        start_c = int(sim.counters()["collisions"])
        if files is not None:
            files.dir.mkdir(parents=True, exist_ok=True)
            with atomic_write(files.config) as fh:
                fh.write(config.to_toml().encode("utf-8"))
    w0 = _time.perf_counter()
    warm_end = start_c + tr.warmup
    total = tr.warmup + tr.collisions

    def wall():
        return wall_before + _time.perf_counter() - w0

    def done():
        return int(sim.counters()["collisions"]) - start_c

    def checkpoint():
        if files is None:
            return
        d = meter.state_dict() if meter is not None else {
            "state." + k: v for k, v in sim.state().as_arrays().items()}
        d["driver.format"] = DRIVER_FORMAT
        d["driver.wall_s"] = wall()
        d["driver.start_collisions"] = np.int64(start_c)
        write_checkpoint(files.checkpoint, d, config=config)

    stop = []
    first = done()

    def report():
        if progress is None:
            return
        f = done() / total
        w = _time.perf_counter() - w0
        eta = w * (1.0 - f) / (f - first / total) if done() > first else None
        info = {"phase": "measure" if meter is not None else "warmup",
                "collisions": done(), "target_collisions": total, "fraction": f,
                "wall_s": w, "eta_s": eta, "temperature": sim.temperature()}
        try:
            if progress(info):
                stop.append(True)
        except KeyboardInterrupt:
            stop.append(True)

    def interrupted():
        if files is None:
            return RunInterrupted(f"interrupted at core collision {done()} of {total}; no "
                                  "output directory, so nothing was saved", None, done(),
                                  "measure" if meter else "warmup", True)
        checkpoint()
        return RunInterrupted(f"interrupted at core collision {done()} of {total}; "
                              f"checkpoint written to {files.checkpoint}. Resume with: "
                              f"wetgas transport --out {files.dir} --resume",
                              files.checkpoint, done(), "measure" if meter else "warmup",
                              True)

    last_t, last_c = _time.perf_counter(), done()
    with _catch_sigint(catch_sigint) as sigint:
        while done() < total:
            if stop or (sigint is not None and sigint.presses):
                raise interrupted()
            if sigint is not None:
                sigint.in_run = True
            try:
                c = int(sim.counters()["collisions"])
                if c < warm_end:
                    end = piece_end(sim, warm_end)
                    reason = sim.run(collisions=end - c)
                    sim.event_log(clear=True)
                    if reason != "collisions":
                        raise ParameterError("state", f"a gas without further collisions "
                                             f"({reason})", "a state that keeps colliding")
                else:
                    if meter is None:
                        meter = TransportMeter(sim, **_meter_kwargs(config))
                    meter.advance_piece(start_c + total)
            except KeyboardInterrupt:
                raise RunInterrupted("stopped at once, within a piece; the last checkpoint "
                                     "(if any) is kept", None, done(), "measure", True) \
                    from None
            finally:
                if sigint is not None:
                    sigint.in_run = False
            report()
            due_t = (checkpoint_seconds is not None
                     and _time.perf_counter() - last_t >= checkpoint_seconds)
            due_c = checkpoint_every is not None and done() - last_c >= checkpoint_every
            if files is not None and done() < total and (due_t or due_c):
                checkpoint()
                last_t, last_c = _time.perf_counter(), done()
    result = meter.result()
    summary = _summary(result, config, wall(), done(), sim.state())
    if files is not None:
        checkpoint()
        with atomic_write(files.curves) as fh:
            fh.write(_curves_csv(result))
        with atomic_write(files.summary) as fh:
            fh.write((dumps(summary) + "\n").encode("utf-8"))
    report()
    return summary
