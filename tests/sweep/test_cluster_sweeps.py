"""Sweeps on real Dask clusters: LocalCluster sweeps through the CLI, Ctrl-C, SIGKILL and --resume,
and an external `dask scheduler` with two `dask worker` processes on loopback.

Few clusters are started (each costs seconds of start-up); the maps are tiny.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from .conftest import MISSIONS, ROOT, cli_env, comparable, run_cli

PAPER = str(MISSIONS / "paper-6x6.yaml")
NOFLY = str(MISSIONS / "nofly-6x6.yaml")


def _wait_for(cond, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def _journal_lines(out: Path) -> int:
    j = out / ".journal.jsonl"
    return j.read_text().count("\n") if j.exists() else 0


def test_same_rows_on_1_and_4_workers(tmp_path: Path) -> None:
    frames = []
    for n in (1, 4):
        out = tmp_path / f"w{n}"
        t0 = time.perf_counter()
        proc = run_cli("sweep", PAPER, NOFLY, "--methods", "improved,exact", "--seeds", "3",
                       "--workers", str(n), "--out", str(out), "-q")
        elapsed_s = time.perf_counter() - t0
        assert proc.returncode == 0, proc.stderr
        # the wall time shown is the command's, start-up included: it holds start-up and jobs, and
        # no more than the process took
        m = re.search(rf"on {n} worker\(s\) in ([\d.]+) s \(cluster start-up ([\d.]+) s, jobs ([\d.]+) s\)$",
                      proc.stdout.splitlines()[0])
        assert m, proc.stdout
        wall_s, startup_s, jobs_s = (float(x) for x in m.groups())
        assert startup_s > 0 and wall_s + 0.1 >= startup_s + jobs_s and wall_s <= elapsed_s + 0.05
        df = pd.read_parquet(out / "results.parquet")
        assert len(df) == 12 and df.duplicated(["map_sha256", "objective", "method", "seed"]).sum() == 0
        assert (df["error"] == "").all() and df["optimal"].all()
        assert set(df[df["map"] == "paper-6x6"]["value"]) == {42.0}
        csv = pd.read_csv(out / "results.csv", keep_default_na=False)
        assert len(csv) == 12 and list(csv.columns) == list(df.columns)
        assert "| paper-6x6 | improved | 3 | 0 | 42.00 ± 0.00 | 42.00 | 0.00 % | 100 % |" in (out / "summary.md").read_text()
        assert (out / "quality_vs_time.png").stat().st_size > 1000 and (out / "quality_per_map.png").exists()
        frames.append(comparable(df))
    pd.testing.assert_frame_equal(frames[0], frames[1])


def _boom_on_odd_seeds(survey_map, map_sha256: str, method: str, seed: int):
    from mavsurv.sweep.objectives import Outcome

    if seed % 2:
        raise ValueError(f"seed {seed} fails on purpose")
    return Outcome(value=1.0, reference=1.0, iterations=0)


def test_a_failing_job_is_a_row_and_the_sweep_goes_on(tmp_path: Path) -> None:
    """Every input a client can check is refused before the cluster starts, so the failures left are
    the worker's; an objective that fails for odd seeds stands in for one (on an in-process cluster,
    where the objective registered here exists on the worker too)."""
    from distributed import Client, LocalCluster

    from mavsurv.sweep.engine import run_sweep
    from mavsurv.sweep.jobs import MapSource, build_grid
    from mavsurv.sweep.objectives import OBJECTIVES, Objective, register_objective

    register_objective(Objective(name="flaky", methods=("boom",), metric="reward", reference="optimum",
                                 higher_is_better=True, run=_boom_on_odd_seeds, params=lambda m: {}))
    try:
        src = MapSource.read(PAPER)
        jobs = build_grid([src], ["route", "flaky"], ["exact", "boom"], [0, 1, 2, 3])
        with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address="127.0.0.1:0",
                          scheduler_kwargs={"dashboard": False}) as cluster, \
                Client(cluster) as client:
            report = run_sweep(jobs, {src.sha256: src.text}, tmp_path, client=client)
    finally:
        OBJECTIVES.pop("flaky")
    assert (report.total, report.done, report.failed) == (8, 6, 2)
    df = pd.read_parquet(tmp_path / "results.parquet")
    bad = df[df["error"] != ""]
    assert sorted(bad["seed"]) == [1, 3] and set(bad["objective"]) == {"flaky"}
    assert bad["error"].str.startswith("ValueError: seed ").all()
    assert (df[df["objective"] == "route"]["value"] == 42.0).all()


def test_ctrl_c_keeps_what_finished_a_kill_loses_only_the_batches_in_flight_and_resume_completes(tmp_path: Path) -> None:
    out = tmp_path / "out"
    args = [sys.executable, "-m", "mavsurv", "sweep", PAPER, "--methods", "paper", "--seeds", "120",
            "--workers", "2", "--out", str(out), "-q"]

    # 1. Ctrl-C (SIGINT to the sweep process) once some batches have finished
    proc = subprocess.Popen(args, cwd=ROOT, env=cli_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        _wait_for(lambda: _journal_lines(out) >= 1 or proc.poll() is not None, 120, "a first finished batch")
        os.kill(proc.pid, signal.SIGINT)
        t0 = time.monotonic()
        _, err = proc.communicate(timeout=60)
        stop_s = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err
    assert "run the same command with --resume to finish" in err and stop_s < 30
    kept = pd.read_parquet(out / "results.parquet")
    assert 1 <= len(kept) < 120 and (kept["error"] == "").all()

    # 2. without --resume the directory is refused, before any work
    refused = run_cli(*args[3:])
    assert refused.returncode == 2 and "add --resume to continue it" in refused.stderr

    # 3. --resume, then SIGKILL the whole process group (sweep and its workers) mid-run
    proc = subprocess.Popen([*args, "--resume"], cwd=ROOT, env=cli_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        _wait_for(lambda: _journal_lines(out) >= 1 or proc.poll() is not None, 120, "a batch of the resumed run")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=30)
    journal = _journal_lines(out)
    assert journal >= 1

    # 4. --resume again: completes, no duplicate rows, nothing kept was run twice
    done = run_cli(*args[3:], "--resume")
    assert done.returncode == 0, done.stderr
    already = int(done.stdout.split(" already done")[0].rsplit(", ", 1)[1])
    assert already >= len(kept) + journal
    df = pd.read_parquet(out / "results.parquet")
    assert sorted(df["seed"]) == list(range(120)) and (df["error"] == "").all()
    assert not (out / ".journal.jsonl").exists()
    pd.testing.assert_frame_equal(comparable(kept).reset_index(drop=True),
                                  comparable(df[df["seed"].isin(kept["seed"])]).reset_index(drop=True))


@pytest.fixture()
def dask_cluster(tmp_path: Path):
    """A real `dask scheduler` and two `dask worker` processes on loopback (ephemeral port)."""
    yield from _external_cluster(tmp_path, "127.0.0.1", 2)


def _external_cluster(tmp_path: Path, host: str, n_workers: int):
    dask = shutil.which("dask")
    if dask is None:
        pytest.fail("the `dask` command is not installed (dask[distributed] is in the [test] extra)")
    sched_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([dask, "scheduler", "--host", host, "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(sched_file)], env=cli_env(), cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        _wait_for(lambda: sched_file.exists() and sched_file.stat().st_size > 0, 60, "the scheduler file")
        address = json.loads(sched_file.read_text())["address"]
        procs += [subprocess.Popen([dask, "worker", "--scheduler-file", str(sched_file), "--nthreads", "1",
                                    "--no-nanny", "--no-dashboard", "--host", host], env=cli_env(), cwd=ROOT,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(n_workers)]
        from distributed import Client

        with Client(address, timeout="30s") as c:
            c.wait_for_workers(n_workers, timeout=90)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_sweep_and_tune_on_an_external_scheduler(dask_cluster: str, tmp_path: Path) -> None:
    from mavsurv.sweep.runner import warm_up

    assert dask_cluster.startswith("tcp://127.0.0.1:")
    warm_up()  # compiles into the on-disk cache if this checkout's is cold; the workers must then only load it
    out = tmp_path / "ext"
    proc = run_cli("sweep", PAPER, NOFLY, "--methods", "improved,exact", "--seeds", "4", "--scheduler", dask_cluster,
                   "--out", str(out), "-q")
    assert proc.returncode == 0, proc.stderr
    assert "16 jobs, 0 already done, 16 run, 0 failed, on 2 worker(s)" in proc.stdout
    assert "0 compiled (all from the on-disk cache)" in proc.stdout
    df = pd.read_parquet(out / "results.parquet")
    assert len(df) == 16 and df["optimal"].all() and (df["host"] != "").all()

    tune_args = ("tune", PAPER, "--trials-per-eval", "4", "--max-evaluations", "4", "--json")
    on_cluster = run_cli(*tune_args, "--scheduler", dask_cluster)
    on_threads = run_cli(*tune_args)
    assert on_cluster.returncode == 0 and on_threads.returncode == 0, on_cluster.stderr + on_threads.stderr
    a, b = json.loads(on_cluster.stdout)["maps"][0], json.loads(on_threads.stdout)["maps"][0]
    assert a == b and a["evaluations"] == 4 and a["converged"] is False


def test_a_scheduler_on_ipv6_loopback(tmp_path: Path) -> None:
    # dask wants the brackets on --host too
    for address in _external_cluster(tmp_path, "[::1]", 1):
        assert address.startswith("tcp://[::1]:")
        out = tmp_path / "v6"
        proc = run_cli("sweep", PAPER, "--methods", "exact", "--seeds", "2", "--scheduler", address,
                       "--out", str(out), "-q")
        assert proc.returncode == 0, proc.stderr
        assert "2 jobs, 0 already done, 2 run, 0 failed, on 1 worker(s)" in proc.stdout
        assert len(pd.read_parquet(out / "results.parquet")) == 2


def test_inputs_are_checked_before_any_work(tmp_path: Path, too_big_map: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    estate = str(MISSIONS / "estate-50x50.yaml")
    cases = [
        (("sweep", PAPER, str(too_big_map), "--out", str(tmp_path / "o1")), "over its limit"),
        (("sweep", estate, "--objectives", "route", "--out", str(tmp_path / "o2")),
         "estate-50x50.yaml: field 'end': missing"),
        (("sweep", estate, "--methods", "paper", "--out", str(tmp_path / "o3")), "--methods: 'paper' not offered"),
        (("sweep", PAPER, estate, "--methods", "paper", "--out", str(tmp_path / "o4")),
         "estate-50x50.yaml: --methods paper not offered by its objective tour (which takes improved, exact)"),
        (("sweep", str(MISSIONS / "none-*.yaml")), "none-*.yaml: matches no map file"),
        (("sweep", PAPER, "--methods", "greedy"), "--methods: 'greedy' not offered"),
        (("sweep", PAPER, "--out", str(blocker / "sub")), "not writable"),
        (("sweep", PAPER, "--scheduler", "127.0.0.1"), "not a Dask scheduler address"),
        (("sweep", PAPER, "--scheduler", "tcp://::1:8786"), "an IPv6 host in brackets"),
        (("sweep", PAPER, "--scheduler", "tcp://[::1]:99999"), "port 99999 is not in 1-65535"),
        (("sweep", PAPER, "--seeds", "2", "--seed-list", "1"), "not both"),
    ]
    for args, msg in cases:
        proc = run_cli(*args)
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and msg in proc.stderr, (args, proc.stderr)
        assert proc.stderr.startswith("mavsurv: error: ")
    assert not any((tmp_path / f"o{i}").exists() for i in range(1, 5))  # refused before anything was written


def test_other_commands_do_not_load_dask_or_pandas() -> None:
    code = ("import sys, mavsurv.cli, mavsurv.sweep\n"
            "bad = {'dask', 'distributed', 'pandas', 'pyarrow'} & {k.split('.')[0] for k in sys.modules}\n"
            "assert not bad, bad\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=cli_env(), capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
