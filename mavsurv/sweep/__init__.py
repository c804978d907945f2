"""Sweeps: run every (map, objective, method, seed) job of a study on Dask distributed.

:mod:`~mavsurv.sweep.jobs` builds the grid, :mod:`~mavsurv.sweep.objectives` holds
the objective -> runner table, :mod:`~mavsurv.sweep.runner` runs a batch on a worker,
:mod:`~mavsurv.sweep.batching` sizes batches, :mod:`~mavsurv.sweep.engine` drives the
cluster, :mod:`~mavsurv.sweep.results` keeps results.parquet/csv, and
:mod:`~mavsurv.sweep.summary` writes summary.md and the plots;
:mod:`~mavsurv.sweep.cluster_trials` fans tuning trials out over a cluster.

Dask, pandas and pyarrow (the ``mavsurv[cluster]`` extra) are imported only when a
sweep runs; names here are re-exported lazily.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from mavsurv.sweep.engine import SweepReport as SweepReport
    from mavsurv.sweep.engine import run_sweep as run_sweep
    from mavsurv.sweep.jobs import Job as Job
    from mavsurv.sweep.jobs import MapSource as MapSource
    from mavsurv.sweep.jobs import build_grid as build_grid
    from mavsurv.sweep.objectives import OBJECTIVES as OBJECTIVES
    from mavsurv.sweep.objectives import Objective as Objective
    from mavsurv.sweep.objectives import register_objective as register_objective

_EXPORTS = {
    "SweepReport": "engine",
    "run_sweep": "engine",
    "Job": "jobs",
    "MapSource": "jobs",
    "build_grid": "jobs",
    "OBJECTIVES": "objectives",
    "Objective": "objectives",
    "register_objective": "objectives",
}

__all__ = ["OBJECTIVES", "Job", "MapSource", "Objective", "SweepReport", "build_grid", "register_objective",
           "run_sweep"]


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
