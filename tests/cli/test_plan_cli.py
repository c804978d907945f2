"""`mavsurv plan` and `mavsurv reproduce` end to end through the real CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from mavsurv.cli import main

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "missions" / "paper-6x6.yaml"


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mavsurv.cli", *args], capture_output=True, text=True,
                          timeout=240)


def test_methods_match_planner() -> None:
    from mavsurv.cli.plan import METHOD_NAMES
    from mavsurv.planning.planner import METHODS

    assert set(METHOD_NAMES) == set(METHODS)


def test_plan_json_exact(tmp_path: Path) -> None:
    res = CliRunner().invoke(main, ["plan", "--grid", str(PAPER), "--method", "exact", "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    for key in ("route", "waypoints", "reward", "optimal_reward", "iterations", "targets_visited",
                "method", "seed"):
        assert key in doc
    assert doc["reward"] == pytest.approx(42.0)
    assert doc["optimal_reward"] == pytest.approx(42.0)
    assert doc["route"][0] == [0, 2] and doc["route"][-1] == [0, 0]
    assert len(doc["waypoints"]) == len(doc["route"])
    assert sorted(doc["targets_visited"]) == ["gate", "tower", "yard"]
    lat, lon = doc["waypoints"][0]
    assert 47.39 < lat < 47.41 and 8.54 < lon < 8.55


def test_plan_default_learns_optimum_and_writes_files(tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["plan", "--grid", str(PAPER), "--seed", "3", "--out", str(out), "-q"])
    assert res.exit_code == 0, res.output
    assert "optimum 42.00" in res.output
    for name in ("route.json", "route.png", "convergence.png", "paper-6x6.plan", "paper-6x6.waypoints",
                 "paper-6x6.geojson", "paper-6x6.kml"):
        assert (out / name).stat().st_size > 0, name
    assert (out / "route.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = json.loads((out / "route.json").read_text())
    assert doc["method"] == "improved" and doc["seed"] == 3
    assert doc["reward"] >= 0.99 * doc["optimal_reward"]
    assert not list(out.glob(".*.tmp"))


def test_plan_same_seed_same_route() -> None:
    args = ["plan", "--grid", str(PAPER), "--method", "paper", "--seed", "11", "--json"]
    a = json.loads(CliRunner().invoke(main, args).stdout)
    b = json.loads(CliRunner().invoke(main, args).stdout)
    assert a["route"] == b["route"] and a["iterations"] == b["iterations"]


def _bad_map(tmp_path: Path, **changes) -> Path:
    d = yaml.safe_load(PAPER.read_text())
    d.update(changes)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


BAD = {
    "malformed": None,
    "missing field": {"rows": None},
    "target outside": {"targets": [{"name": "x", "cell": [9, 9]}]},
    "target on no-fly": {"no_fly": [[2, 5]]},
    "unreachable target": {"no_fly": [[1, 4], [1, 5], [2, 4], [3, 4], [3, 5]]},
    "start == end": {"end": [0, 2]},
    "non-positive size": {"cell_size_m": -20},
    "horizon too short": {"horizon": 1},
}


@pytest.mark.parametrize("case", list(BAD))
def test_plan_bad_input_one_line_exit_2_nothing_written(case: str, tmp_path: Path) -> None:
    if BAD[case] is None:
        p = tmp_path / "bad.yaml"
        p.write_text("name: x\norigin: {lat_deg: 47\n")
    else:
        p = _bad_map(tmp_path, **BAD[case])
    out = tmp_path / "out"
    proc = _run("plan", "--grid", str(p), "--out", str(out), "-q")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("mavsurv: error: ") and "field '" in lines[0]
    assert "Traceback" not in proc.stderr
    assert not out.exists()


def test_plan_missing_file_and_bad_method(tmp_path: Path) -> None:
    proc = _run("plan", "--grid", str(tmp_path / "none.yaml"))
    assert proc.returncode == 2 and "cannot read" in proc.stderr
    proc = _run("plan", "--grid", str(PAPER), "--method", "magic")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr


def test_reproduce_small(tmp_path: Path) -> None:
    out = tmp_path / "rep"
    res = CliRunner().invoke(main, ["reproduce", "--grid", str(PAPER), "--trials", "6", "--workers", "2",
                                    "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["trials"] == 6 and doc["optimum"] == pytest.approx(42.0)
    assert set(doc["methods"]) >= {"paper", "scheduled", "improved"}
    for stats in doc["methods"].values():
        assert 0.0 < stats["mean_reward"] <= 42.0 + 1e-9
        assert stats["mean_iterations"] > 0
    assert doc["methods"]["scheduled"]["mean_iterations"] == 320_000
    assert doc["methods"]["improved"]["share_optimal"] == 1.0
    # the paper's own Table II figures stand beside ours
    assert doc["paper"]["paper"]["mean_reward"] == 39.0
    assert doc["paper"]["scheduled"]["std_reward"] == 4.12
    md = (out / "table.md").read_text()
    assert "250,853" in md and "320,000" in md and "39.0" in md
    assert json.loads((out / "table.json").read_text()) == doc


@pytest.mark.parametrize("args", [
    ["plan", "--grid", str(PAPER), "--method", "magic"],
    ["plan"],
    ["plan", "--grid", str(PAPER), "--speed-m-s", "inf"],
    ["plan", "--grid", str(PAPER), "--altitude-m", "nan"],
    ["plan", "--grid", str(PAPER), "--loop", "twice"],
])
def test_usage_errors_are_one_line_exit_2(args: list[str], tmp_path: Path) -> None:
    proc = _run(*args, "--out", str(tmp_path / "o")) if args[1:] else _run(*args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mavsurv: error: "), proc.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("args", [
    ["fly", "--grid", str(PAPER), "--speedup", "nan"],
    ["upload", str(PAPER), "--udp", "127.0.0.1:9", "--timeout-s", "nan"],
    ["export", str(PAPER), "--format", "plan", "--hold-s", "inf"],
])
def test_non_finite_numbers_refused_everywhere(args: list[str]) -> None:
    proc = _run(*args)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
    assert "is not a finite number" in proc.stderr
