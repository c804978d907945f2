"""Run jobs on a worker: one batch in, one row per job out; a failing job becomes an error row.

Everything here runs in the worker process (a Dask worker, or the client for a
one-process run) and imports no Dask.  The row of a job depends only on the job
and the map text, except the measurement columns ``wall_s``, ``peak_rss_mb`` and
``host`` (:data:`MEASURED`).
"""

from __future__ import annotations

import os
import resource
import socket
import sys
import time
from collections.abc import Sequence
from typing import Any

from mavsurv.survey.survey_map import SurveyMap
from mavsurv.sweep.jobs import Job
from mavsurv.sweep.objectives import OBJECTIVES, OPTIMAL_TOL, params_hash

#: Columns of results.parquet / results.csv, in order.
COLUMNS: tuple[str, ...] = (
    "map", "map_path", "map_sha256", "objective", "method", "seed",
    "metric", "value", "reference", "gap", "optimal", "iterations", "params_sha",
    "wall_s", "peak_rss_mb", "mavsurv_version", "host", "error",
)
#: Columns that measure the run rather than its result (they differ between runs).
MEASURED: tuple[str, ...] = ("wall_s", "peak_rss_mb", "host")

_MAPS: dict[str, SurveyMap] = {}


def _version() -> str:
    from mavsurv import __version__

    return __version__


def _peak_rss_mb() -> float:
    """Peak resident set of this worker process so far (Linux reports KiB, macOS bytes)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024 * 1024) if sys.platform == "darwin" else peak / 1024


def cached_map(sha: str, text: str, path: str) -> SurveyMap:
    """The map of hash ``sha``, parsed from ``text`` once per worker process."""
    smap = _MAPS.get(sha)
    if smap is None:
        if len(_MAPS) >= 64:
            _MAPS.clear()
        smap = _MAPS[sha] = SurveyMap.from_yaml_text(text, path=path)
    return smap


def failed_row(job: Job, error: str, *, host: str = "") -> dict[str, Any]:
    """The row of a job that did not produce a result (``error`` says why)."""
    obj = OBJECTIVES.get(job.objective)
    return {
        "map": job.map_name, "map_path": job.map_path, "map_sha256": job.map_sha256,
        "objective": job.objective, "method": job.method, "seed": job.seed,
        "metric": obj.metric if obj else "", "value": float("nan"), "reference": float("nan"),
        "gap": float("nan"), "optimal": False, "iterations": 0, "params_sha": "",
        "wall_s": 0.0, "peak_rss_mb": float("nan"), "mavsurv_version": _version(), "host": host,
        "error": error,
    }


def run_job(job: Job, map_text: str) -> dict[str, Any]:
    """Run one job; a failure is returned as a row with ``error`` set, never raised."""
    obj = OBJECTIVES.get(job.objective)
    row = failed_row(job, "", host=socket.gethostname())
    t0 = time.perf_counter()
    try:
        if obj is None:
            raise ValueError(f"objective {job.objective!r} is not registered on this worker")
        row["params_sha"] = params_hash(obj.params(job.method))
        out = obj.run(cached_map(job.map_sha256, map_text, job.map_path), job.map_sha256, job.method, job.seed)
        gap = obj.gap(out.value, out.reference)
        row.update(value=float(out.value), reference=float(out.reference), gap=gap,
                   optimal=bool(gap <= OPTIMAL_TOL), iterations=int(out.iterations))
    except Exception as exc:  # a failing job is recorded, the sweep goes on
        row["error"] = error_text(exc)
    row["wall_s"] = time.perf_counter() - t0
    row["peak_rss_mb"] = _peak_rss_mb()
    return row


def error_text(exc: BaseException) -> str:
    """One line naming an exception: its type and the first line of its message."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}"[:500].rstrip(": ")


def run_batch(jobs: Sequence[Job], map_texts: dict[str, str]) -> list[dict[str, Any]]:
    """Run ``jobs`` in order; ``map_texts`` maps each job's map hash to the map file's text."""
    return [run_job(j, map_texts[j.map_sha256]) for j in jobs]




def warm_up() -> dict[str, Any]:
    """Load the numba kernels in this process (from the on-disk cache when it is warm).

    Runs one tiny learning trial, so a worker pays the kernels' load (or compile) once,
    before its first job.  Returns the host, the pid, the seconds it took and the
    kernels' numba cache hits and misses (a miss is a compilation).
    """
    t0 = time.perf_counter()
    from mavsurv.planning.learners import kernel
    from mavsurv.planning.learners.jit_cache import TINY_MAP

    smap = SurveyMap.from_yaml_text(TINY_MAP, path="<warm-up>")
    OBJECTIVES["route"].run(smap, "warm-up", "improved", 0)
    hits = misses = 0
    for fn in kernel.dispatchers():
        hits += sum(fn.stats.cache_hits.values())
        misses += sum(fn.stats.cache_misses.values())
    return {"host": socket.gethostname(), "pid": os.getpid(), "warm_s": time.perf_counter() - t0,
            "cache_hits": hits, "cache_misses": misses}
