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
import importlib.util
from typing import TYPE_CHECKING, Any

from mavsurv.errors import InputError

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

__all__ = ["CLUSTER_MODULES", "OBJECTIVES", "Job", "MapSource", "Objective", "SweepReport", "build_grid",
           "register_objective", "require_cluster", "run_sweep"]

#: The modules of the ``cluster`` extra (pyproject.toml): Dask distributed, pandas and pyarrow.
CLUSTER_MODULES: tuple[str, ...] = ("distributed", "pandas", "pyarrow")


def require_cluster(command: str, modules: tuple[str, ...] = CLUSTER_MODULES) -> None:
    """Refuse to run ``command`` without the ``cluster`` extra, in one line naming what is missing.

    Checked before any input is read or any cluster starts (found, not imported: no cost).

    Raises:
        InputError: ``mavsurv sweep: distributed, pandas not installed; it needs the 'cluster'
            extra: pip install 'mavsurv[cluster]'``.
    """
    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise InputError(f"{command}: {', '.join(missing)} not installed; it needs the 'cluster' extra: "
                         "pip install 'mavsurv[cluster]'")


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
