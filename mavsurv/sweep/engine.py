"""Run a sweep on Dask distributed: a LocalCluster, or an existing cluster by address.

Without ``scheduler`` it starts a :class:`distributed.LocalCluster` with one worker
process per core (``threads_per_worker=1``: the numba kernel is single-threaded and
processes keep a crash to one worker).  With ``scheduler="tcp://HOST:PORT"`` it
submits to a running cluster (dask-jobqueue, dask-kubernetes, Coiled, or
``dask scheduler`` plus ``dask worker``; ``docs/sweeps.md``).  Dask is imported
here, inside :func:`run_sweep`, so nothing else pays for it.

Each worker first loads the numba kernels once (:func:`~mavsurv.sweep.runner.warm_up`
through ``client.run``; the kernels' on-disk cache makes that a load, not a
compile).  Batches (:class:`~mavsurv.sweep.batching.Batcher`) are submitted a few
per worker ahead and their rows are stored as each one finishes (each future's
done-callback feeds a queue, which streams like ``as_completed`` but lets the loop
look at a stop flag between batches), so results stream into the output directory.
Ctrl-C and SIGTERM set that flag: the loop stops at the next batch boundary, never
inside a half-written table, and the cluster is closed without waiting for jobs.
"""

from __future__ import annotations

import contextlib
import logging
import math
import queue
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mavsurv.errors import InputError, MavsurvError
from mavsurv.sweep.batching import Batcher
from mavsurv.sweep.jobs import Job
from mavsurv.sweep.results import ResultsStore
from mavsurv.sweep.runner import error_text, failed_row, run_batch, warm_up

#: ``progress(done, failed, total)`` over the jobs this run executes.
SweepProgress = Callable[[int, int, int], None]

#: Batches queued per worker beyond the one it runs, so no worker waits for the client.
AHEAD_PER_WORKER = 2


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepReport:
    """What a sweep run did.

    Attributes:
        total: jobs in the grid.
        skipped: jobs already in results.parquet (``resume``).
        done: jobs run now without error.
        failed: jobs run now that recorded an error.
        interrupted: stopped by Ctrl-C (or SIGTERM) before the end.
        kept: rows now in results.parquet (one per job that has a result or an error).
        workers: Dask workers used.
        wall_s: from the first submission to the last result (cluster start-up and shut-down excluded).
        startup_s: from the call to the workers being warm (cluster start-up and the kernels' load);
            the command's own wall time, start-up included, is what ``mavsurv sweep`` prints.
        compute_s: sum of the jobs' own ``wall_s``.
        batches: batches submitted.
        warm_up: per worker, what :func:`~mavsurv.sweep.runner.warm_up` returned.
        out: the output directory.
    """

    total: int
    skipped: int
    done: int
    failed: int
    interrupted: bool
    kept: int
    workers: int
    wall_s: float
    compute_s: float
    batches: int
    warm_up: tuple[dict[str, Any], ...]
    out: Path
    startup_s: float = 0.0

    @property
    def overhead_share(self) -> float:
        """Share of the workers' time not spent in jobs: 1 - compute / (wall x workers)."""
        if self.wall_s <= 0 or self.workers < 1:
            return math.nan
        return max(0.0, 1.0 - self.compute_s / (self.wall_s * self.workers))


class SweepInterrupted(MavsurvError):
    """Ctrl-C (exit code 130) or SIGTERM (143) stopped the sweep; finished jobs are kept."""

    exit_code = 130

    def __init__(self, report: SweepReport, *, terminated: bool = False) -> None:
        self.report = report
        self.exit_code = 143 if terminated else 130
        super().__init__(f"interrupted: {report.kept} of {report.total} jobs are in {report.out}; "
                         "run the same command with --resume to finish")


def pending_jobs(jobs: Sequence[Job], store: ResultsStore, resume: bool) -> list[Job]:
    """Jobs still to run: all of them, or with ``resume`` those without a successful row.

    Raises:
        InputError: results exist in the output directory and ``resume`` is off.
    """
    if store.has_results():
        if not resume:
            raise InputError(f"--out {store.out}: holds results of an earlier sweep; "
                             "add --resume to continue it, or choose another --out")
        store.load()
    done = store.done_keys()
    return [j for j in jobs if j.key not in done]


def run_sweep(
    jobs: Sequence[Job],
    map_texts: Mapping[str, str],
    out: Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    progress: SweepProgress | None = None,
    target_batch_s: float = 0.5,
    on_cluster: Callable[[int, tuple[dict[str, Any], ...]], None] | None = None,
    client: Any = None,
) -> SweepReport:
    """Run ``jobs`` and keep one row per job in ``out`` (results.parquet, results.csv).

    Args:
        jobs: the grid (:func:`~mavsurv.sweep.jobs.build_grid`).
        map_texts: map hash -> map file text.
        out: output directory (checked writable beforehand).
        scheduler: address of a running Dask scheduler; None starts a LocalCluster.
        workers: LocalCluster worker processes; None means one per core.
        resume: skip jobs that already have a successful row in ``out``.
        progress: ``progress(done, failed, total)`` after every finished batch.
        target_batch_s: wanted compute seconds per batch.
        on_cluster: called once the workers are warm with (workers, warm-up reports).
        client: a connected ``distributed.Client`` to use instead of ``scheduler`` (e.g.
            ``coiled.Cluster(...).get_client()``); it is left open.

    Raises:
        SweepInterrupted: on Ctrl-C, after storing what finished.
        MavsurvError: the scheduler cannot be reached (exit 1).
    """
    t_call = time.perf_counter()
    import pandas  # noqa: F401 - loaded now, so the first write after a Ctrl-C does not pay for it
    import pyarrow.parquet  # noqa: F401

    from mavsurv.planning.trials import worker_count

    out.mkdir(parents=True, exist_ok=True)
    store = ResultsStore(out)
    todo = pending_jobs(jobs, store, resume)
    skipped = len(jobs) - len(todo)
    if not todo:
        store.flush()
        return SweepReport(total=len(jobs), skipped=skipped, done=0, failed=0, interrupted=False, kept=len(jobs),
                           workers=0, wall_s=0.0, compute_s=0.0, batches=0, warm_up=(), out=out)
    n_local = worker_count(workers)
    done = failed = 0
    compute_s = 0.0
    t_first = t_last = time.perf_counter()
    batcher: Batcher | None = None
    warm: tuple[dict[str, Any], ...] = ()
    n_workers = 0
    interrupted = False
    flying: dict[Any, list[Job]] = {}
    kept = 0
    fast_close = threading.Event()  # set when stopping on a signal: close without waiting for jobs
    caught: list[int] = []
    try:
        with _client(scheduler, n_local, client, fast_close) as cl:
            try:
                warm = tuple(cl.run(warm_up).values())
                n_workers = len(warm)
                if on_cluster is not None:
                    on_cluster(n_workers, warm)
                batcher = Batcher(todo, n_workers, target_s=target_batch_s)
                texts = dict(map_texts)
                finished: queue.Queue[Any] = queue.Queue()  # batches as they finish (done callbacks)
                t_first = t_last = time.perf_counter()

                def submit() -> None:
                    assert batcher is not None
                    batch = batcher.next_batch()
                    if batch:
                        sub = {j.map_sha256: texts[j.map_sha256] for j in batch}
                        fut = cl.submit(run_batch, batch, sub, pure=False)
                        flying[fut] = batch
                        fut.add_done_callback(finished.put)

                for _ in range(n_workers * (1 + AHEAD_PER_WORKER)):
                    submit()
                with _stop_on_signals(caught) as stop:
                    while flying and not stop.is_set():
                        try:
                            fut = finished.get(timeout=0.2)
                        except queue.Empty:
                            continue
                        batch = flying.pop(fut)
                        try:
                            rows = fut.result()
                            batcher.observe(rows)
                        except Exception as exc:  # the worker died or the task could not run: record, go on
                            rows = [failed_row(j, f"worker failure: {error_text(exc)}") for j in batch]
                        submit()  # keep the workers busy before the client writes
                        store.add(rows)
                        n_bad = sum(1 for r in rows if r["error"])
                        failed += n_bad
                        done += len(rows) - n_bad
                        compute_s += sum(float(r["wall_s"]) for r in rows)
                        if progress is not None:
                            progress(done, failed, len(todo))
                        t_last = time.perf_counter()
                    interrupted = stop.is_set()
                    if interrupted:
                        fast_close.set()
            finally:
                kept = len(store.flush())
    except KeyboardInterrupt:
        # the client's close released the batches in flight; a LocalCluster's workers are stopped
        interrupted = True
    report = SweepReport(
        total=len(jobs), skipped=skipped, done=done, failed=failed, interrupted=interrupted, kept=kept,
        workers=n_workers, wall_s=t_last - t_first, compute_s=compute_s,
        batches=len(batcher.sizes) if batcher else 0, warm_up=warm, out=out,
        startup_s=(t_first - t_call) if batcher else time.perf_counter() - t_call,
    )
    if interrupted:
        raise SweepInterrupted(report, terminated=signal.SIGTERM in caught)
    return report


def connect(scheduler: str, *, timeout_s: float = 10.0, workers_timeout_s: float = 60.0) -> Any:
    """A ``distributed.Client`` on a running scheduler that has at least one worker.

    Raises:
        MavsurvError: the scheduler does not answer, or no worker joins it in time (exit 1).
    """
    import distributed

    Client: Any = distributed.Client  # untyped in distributed's stubs
    try:
        client = Client(scheduler, timeout=f"{timeout_s}s")
    except (OSError, TimeoutError) as exc:
        raise MavsurvError(f"cannot reach the Dask scheduler at {scheduler}: {error_text(exc)}") from None
    try:
        client.wait_for_workers(1, timeout=workers_timeout_s)
    except TimeoutError:
        client.close()
        raise MavsurvError(f"no Dask worker joined the scheduler at {scheduler} "
                           f"within {workers_timeout_s:.0f} s") from None
    return client


@contextlib.contextmanager
def _stop_on_signals(caught: list[int]) -> Iterator[threading.Event]:
    """An event set by SIGINT or SIGTERM while the body runs (main thread only).

    The sweep loop checks it between batches, so Ctrl-C never lands inside a half-written
    table; a second Ctrl-C raises KeyboardInterrupt at once.  ``caught`` receives the
    signal numbers.
    """
    stop = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum: int, frame: Any) -> None:
        caught.append(signum)
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Ignore SIGINT while the body runs (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def _client(scheduler: str | None, n_workers: int, given: Any, fast_close: threading.Event) -> Any:
    """``given``, or a Client on ``scheduler`` or on a new LocalCluster, closed afterwards.

    After an exception or with ``fast_close`` set, closing waits at most 2 s for running jobs.
    """
    if given is not None:
        yield given
        return
    import distributed

    Client: Any = distributed.Client  # untyped in distributed's stubs
    LocalCluster: Any = distributed.LocalCluster
    cluster: Any = None
    try:
        if scheduler is None:
            # Ctrl-C in a terminal signals the whole process group: the workers start with SIGINT
            # ignored (the disposition survives exec), so only this process handles it and stops them.
            with _sigint_ignored():
                # The scheduler's HTTP server on an ephemeral loopback port, no dashboard: with
                # dashboard_address=None it takes 8787 and warns on stdout when another cluster holds it.
                cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                       dashboard_address="127.0.0.1:0", scheduler_kwargs={"dashboard": False},
                                       silence_logs=logging.CRITICAL)
            client = Client(cluster)
        else:
            client = connect(scheduler)
    except KeyboardInterrupt:
        if cluster is not None:
            cluster.close(timeout=5)
        raise
    try:
        yield client
    finally:
        # after Ctrl-C, wait less for running jobs before the nannies terminate their workers
        timeout_s = 5 if sys.exc_info()[0] is not None or fast_close.is_set() else 10
        with contextlib.suppress(Exception):
            client.close(timeout=timeout_s)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close(timeout=timeout_s)
