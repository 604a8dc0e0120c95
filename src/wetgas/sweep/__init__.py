"""Parameter sweeps over run configurations: grids, executors, a results store, gathering.

A sweep file (:mod:`wetgas.sweep.spec`) expands a base run configuration over a grid;
:func:`run_sweep` runs the tasks on an executor (:mod:`wetgas.sweep.executors`: serial,
a process pool, dask.distributed) into a store (:mod:`wetgas.sweep.store`: one netCDF
file per task), and :func:`open_store` / :func:`gather` turn the store into one xarray
Dataset (:mod:`wetgas.sweep.gather`).  The user guide is docs/sweeps.md.
"""

from wetgas.sweep.gather import gather, open_store
from wetgas.sweep.run import run_sweep, status
from wetgas.sweep.spec import SweepError, SweepSpec, load_sweep, parse_sweep

open = open_store  # noqa: A001 - the name issue 9 asks for: wetgas.sweep.open(DIR)

__all__ = ["SweepError", "SweepSpec", "gather", "load_sweep", "open", "open_store",
           "parse_sweep", "run_sweep", "status"]
