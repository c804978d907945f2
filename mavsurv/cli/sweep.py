"""``mavsurv sweep`` and ``mavsurv tune``: studies over many maps and seeds, on Dask distributed.

The logic lives in :mod:`mavsurv.sweep`; Dask, pandas and pyarrow are imported only
when one of these commands runs.  Every input is checked before a cluster starts.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

import click

from mavsurv.cli import main
from mavsurv.cli.common import echo_json
from mavsurv.errors import InputError

#: scheme://HOST:PORT, an IPv6 host in brackets as Dask writes it (tcp://[::1]:8786)
_ADDRESS_RE = re.compile(r"^(tcp|tls|ws|wss|ucx)://(\[[0-9A-Fa-f:.]+\]|[^\s/:\[\]]+):(\d{1,5})$")


def _names(values: tuple[str, ...]) -> list[str] | None:
    """``--methods a,b --methods c`` -> [a, b, c]; None when not given."""
    if not values:
        return None
    return [v.strip() for item in values for v in item.split(",") if v.strip()]


def _check_address(scheduler: str | None, workers: int | None) -> None:
    if scheduler is None:
        return
    m = _ADDRESS_RE.match(scheduler)
    if not m:
        raise InputError(f"--scheduler {scheduler}: not a Dask scheduler address such as tcp://HOST:PORT "
                         "(an IPv6 host in brackets: tcp://[::1]:8786)")
    if not 1 <= int(m.group(3)) <= 65535:
        raise InputError(f"--scheduler {scheduler}: port {int(m.group(3))} is not in 1-65535")
    if workers is not None:
        raise InputError("--workers sizes the local cluster; a cluster given by --scheduler has its own workers")


class _Bar:
    """A progress bar on stderr with ETA and done/failed counts, drawn once the workers are warm.

    It starts when the cluster is up (``start``), so the ETA is not skewed by start-up.
    """

    def __init__(self, total: int, quiet: bool) -> None:
        self._bar: Any = None
        self._seen = 0
        self._total = total
        self._quiet = quiet

    def start(self, _workers: int = 0, _warm: Any = None) -> None:
        if not self._quiet and self._total and self._bar is None:
            self._bar = click.progressbar(length=self._total, label="sweep", file=sys.stderr, show_eta=True,
                                          item_show_func=lambda s: s)
            self._bar.__enter__()

    def __call__(self, done: int, failed: int, total: int) -> None:
        if self._bar is None:
            return
        self._bar.length = total
        self._bar.update(done + failed - self._seen, f"{done} done, {failed} failed")
        self._seen = done + failed

    def close(self) -> None:
        if self._bar is not None:
            self._bar.__exit__(None, None, None)
            self._bar = None


@main.command("sweep")
@click.argument("maps", nargs=-1, required=True)
@click.option("--methods", multiple=True, metavar="M[,M...]",
              help="Methods to run (default: every method of each objective).")
@click.option("--objectives", multiple=True, metavar="O[,O...]",
              help="Objectives for every map (default: each map's own objective: field).")
@click.option("--seeds", "n_seeds", type=int, default=None, help="Seeds 0..N-1 (default 10).")
@click.option("--seed-list", default=None, metavar="S[,S...]", help="Explicit seeds instead of --seeds.")
@click.option("--out", "out_dir", default="sweep-results", show_default=True, type=click.Path(),
              help="Directory for results.parquet, results.csv, summary.md and plots.")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="A running Dask scheduler, tcp://HOST:PORT or tcp://[IPv6]:PORT (default: a local cluster).")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Worker processes of the local cluster (default: one per core).")
@click.option("--resume", is_flag=True, help="Keep results already in --out and run only the missing jobs.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
def sweep_cmd(maps: tuple[str, ...], methods: tuple[str, ...], objectives: tuple[str, ...], n_seeds: int | None,
              seed_list: str | None, out_dir: str, scheduler: str | None, workers: int | None, resume: bool,
              quiet: bool) -> None:
    """Run a study over maps, methods and seeds on Dask.

    Every (map, objective, method, seed) job; one row per job.
    MAPS_OR_GLOBS are map files or globs ('maps/**/*.yaml').  Results go to
    results.parquet and results.csv as jobs finish; summary.md and two plots are
    written at the end.  A failing job is recorded with its error and the sweep
    goes on (exit 1 at the end).  Ctrl-C stops within seconds and keeps what
    finished; --resume runs only the jobs without a successful row.
    """
    import time

    from mavsurv.sweep import require_cluster
    from mavsurv.sweep.jobs import MapSource, build_grid, expand_maps, parse_seeds
    from mavsurv.sweep.results import check_out_dir

    t0 = time.perf_counter()  # the summary's wall time counts from here: cluster start-up included
    require_cluster("mavsurv sweep")
    paths = expand_maps(maps)
    seeds = parse_seeds(n_seeds, seed_list)
    _check_address(scheduler, workers)
    sources = [MapSource.read(p) for p in paths]
    for src in sources:
        if src.fleet:
            click.echo(f"mavsurv: note: {src.path}: its fleet: block is not swept; its jobs plan one drone's loop "
                       "(a fleet: mavsurv plan, docs/fleet.md)", err=True)
    jobs = build_grid(sources, _names(objectives), _names(methods), seeds)
    out = Path(out_dir)
    check_out_dir(out)

    from mavsurv.sweep.engine import SweepInterrupted, run_sweep
    from mavsurv.sweep.results import ResultsStore
    from mavsurv.sweep.summary import write_reports

    texts = {s.sha256: s.text for s in sources}
    bar = _Bar(len(jobs), quiet)  # sized again by the first update when --resume skips jobs
    try:
        report = run_sweep(jobs, texts, out, scheduler=scheduler, workers=workers, resume=resume, progress=bar,
                           on_cluster=bar.start)
    except SweepInterrupted as exc:
        bar.close()
        write_reports(ResultsStore(out).load(), out, plots=False)  # quick: the plots come with the last run
        click.echo(f"mavsurv: {exc}", err=True)
        sys.exit(exc.exit_code)
    finally:
        bar.close()
    written = write_reports(ResultsStore(out).load(), out)
    if report.batches:
        click.echo(f"sweep: {report.total} jobs, {report.skipped} already done, {report.done} run, "
                   f"{report.failed} failed, on {report.workers} worker(s) in {time.perf_counter() - t0:.1f} s "
                   f"(cluster start-up {report.startup_s:.1f} s, jobs {report.wall_s:.1f} s)")
    else:
        click.echo(f"sweep: {report.total} jobs, {report.skipped} already done, nothing to run")
    if report.batches:
        click.echo(f"batches: {report.batches} (mean {(report.done + report.failed) / report.batches:.1f} jobs); "
                   f"job compute {report.compute_s:.1f} s; scheduling and idle {report.overhead_share * 100:.1f} %")
        misses = sum(int(w["cache_misses"]) for w in report.warm_up)
        warm_s = max(float(w["warm_s"]) for w in report.warm_up)
        click.echo(f"numba: kernels warm on {len(report.warm_up)} worker(s) in at most {warm_s:.2f} s, "
                   f"{misses} compiled ({'all from the on-disk cache' if not misses else 'cache was cold'})")
    click.echo("wrote " + ", ".join(str(p) for p in [out / "results.parquet", out / "results.csv", *written]))
    if report.failed:
        click.echo(f"mavsurv: error: {report.failed} job(s) failed; their errors are in "
                   f"{out / 'summary.md'} and the error column", err=True)
        sys.exit(1)


@main.command("tune")
@click.argument("maps", nargs=-1, required=True)
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Run each evaluation's trials on this Dask scheduler (default: local threads).")
@click.option("--workers", type=click.IntRange(min=1), default=None, help="Local threads (default: all cores).")
@click.option("--trials-per-eval", default=40, show_default=True, type=click.IntRange(min=1),
              help="Trials per Nelder-Mead evaluation.")
@click.option("--max-evaluations", default=60, show_default=True, type=click.IntRange(min=1),
              help="Evaluation budget per map.")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0),
              help="Base seed of the tuning trials (a stream disjoint from evaluation seeds).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def tune_cmd(maps: tuple[str, ...], scheduler: str | None, workers: int | None, trials_per_eval: int,
             max_evaluations: int, seed: int, as_json: bool) -> None:
    """Tune the paper method's constants on each map.

    (C_lr, C_avg, C_std) by Nelder-Mead.
    Trials are seeded from the tuning stream, disjoint from the seeds of
    reproduce and sweep.  With --scheduler each evaluation's trials fan out over
    the cluster; the result is the same as on local threads.
    """
    from mavsurv.sweep import require_cluster
    from mavsurv.sweep.jobs import MapSource, expand_maps

    if scheduler is not None:
        require_cluster("mavsurv tune --scheduler", ("distributed",))
    _check_address(scheduler, workers)
    sources = [MapSource.read(p) for p in expand_maps(maps)]

    from mavsurv.planning.tune import tune
    from mavsurv.survey.survey_map import SurveyMap

    client: Any = None
    if scheduler is not None:
        from mavsurv.sweep.engine import connect

        client = connect(scheduler)
    docs = []
    try:
        for src in sources:
            trials = None
            if client is not None:
                from mavsurv.sweep.cluster_trials import ClusterTrials

                trials = ClusterTrials(client, src)
            res = tune(SurveyMap.from_yaml_text(src.text, path=src.path), trials_per_eval=trials_per_eval,
                       seed=seed, workers=workers, max_evaluations=max_evaluations, trials=trials)
            doc = {"map": src.name, "path": src.path, "c_lr": res.x[0], "c_avg": res.x[1], "c_std": res.x[2],
                   "mean_reward": res.objective, "evaluations": res.n_evaluations, "converged": res.converged,
                   "trials_per_eval": trials_per_eval, "seed": seed}
            docs.append(doc)
            if not as_json:
                verdict = ("converged (xatol = fatol = 0.001)" if res.converged
                           else f"did NOT converge: stopped at the budget of {max_evaluations} evaluations")
                click.echo(f"{src.name}: C_lr {res.x[0]:.3f}, C_avg {res.x[1]:.3f}, C_std {res.x[2]:.3f}; "
                           f"mean reward {res.objective:.2f} over {trials_per_eval} tuning trials; "
                           f"{res.n_evaluations} evaluations; {verdict}")
    finally:
        if client is not None:
            client.close()
    if as_json:
        echo_json({"maps": docs})
