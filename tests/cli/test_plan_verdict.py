"""`mavsurv plan` never passes a poor plan silently: a capped learner exits 1 with one line,
--allow-partial keeps it, no mission misses the end, a fallback is labelled fallback-exact."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.mission import formats
from mavsurv.mission.items import MavCmd
from mavsurv.survey.random_maps import random_map
from mavsurv.survey.survey_map import SurveyMap

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "missions" / "paper-6x6.yaml"
HARBOUR = ROOT / "missions" / "harbour-8x8.yaml"


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    """In a real process: exit code and stderr exactly as a shell sees them."""
    return subprocess.run([sys.executable, "-m", "mavsurv", *args], capture_output=True, text=True, timeout=240,
                          cwd=ROOT)


def _invoke(*args: str) -> subprocess.CompletedProcess[str]:
    """In this process (no start-up per call): exit code, stdout and stderr apart."""
    res = CliRunner().invoke(main, list(args))
    return subprocess.CompletedProcess(list(args), res.exit_code, res.stdout, res.stderr)


def test_a_capped_learner_exits_1_with_one_line_and_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = _run("plan", "--grid", str(PAPER), "--method", "paper", "--max-iterations", "1000", "-q",
                "--out", str(out))
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mavsurv: error: paper-6x6: paper: "), proc.stderr
    assert "stopped at its cap of 1,000 iterations before converging" in lines[0]
    assert "does not reach the end cell [0,0]" in lines[0] and "--allow-partial" in lines[0]
    assert proc.stdout == "" and not out.exists()


def test_allow_partial_keeps_it_but_writes_no_mission_that_misses_the_end(tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = _invoke("plan", "--grid", str(PAPER), "--method", "paper", "--max-iterations", "1000", "-q",
                   "--out", str(out), "--allow-partial")
    assert proc.returncode == 0, proc.stderr
    assert "mavsurv: warning: paper-6x6: paper: the learner stopped at its cap" in proc.stderr
    assert "no mission built: the route does not land at the end cell [0,0]" in proc.stderr
    assert "(does NOT reach the end)" in proc.stdout and "no mission" in proc.stdout
    assert sorted(p.name for p in out.iterdir()) == ["convergence.png", "route.json", "route.png"]
    doc = json.loads((out / "route.json").read_text())
    assert doc["extra"]["value_source"] == "learner" and doc["extra"]["problems"]


def test_allow_partial_with_a_route_that_lands_at_the_end_writes_that_mission(tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = _invoke("plan", "--grid", str(HARBOUR), "--method", "paper", "--max-iterations", "300000", "-q",
                   "--out", str(out), "--allow-partial", "--json")
    assert proc.returncode == 0, proc.stderr
    assert "stopped at its cap of 300,000 iterations" in proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["extra"]["capped"] and doc["reaches_end"] and doc["problems"]
    smap = SurveyMap.from_yaml(HARBOUR)
    mission = formats.read(out / "harbour-8x8.plan")
    land = [it for it in mission.items if it.command == MavCmd.NAV_LAND]
    lat, lon = smap.grid.cell_to_latlon(smap.end)
    assert len(land) == 1 and land[0].lat_deg == pytest.approx(lat, abs=1e-6)
    assert land[0].lon_deg == pytest.approx(lon, abs=1e-6)


def test_a_capped_default_falls_back_and_is_labelled_fallback_exact(tmp_path: Path) -> None:
    m = random_map(46, rows=8, cols=8, n_targets=4, max_no_fly=10, horizon=30)  # RTDP needs ~100 trials
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(m.to_dict()))
    exact = json.loads(_invoke("plan", "--grid", str(path), "--method", "exact", "--json").stdout)
    proc = _invoke("plan", "--grid", str(path), "--max-iterations", "100", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["value_source"] == "fallback-exact" and doc["proven_optimal"]
    assert doc["reward"] == exact["reward"] and doc["extra"]["learner"]["iterations"] >= 100
    assert doc["extra"]["learner"]["reward"] <= doc["reward"]
    assert "mavsurv: note: the learner stopped at its cap of 100 iterations" in proc.stderr
    assert "(fallback-exact)" in proc.stderr
    text = _invoke("plan", "--grid", str(path), "--max-iterations", "100", "-q")
    assert text.returncode == 0
    assert "value: fallback-exact (dynamic programming), proven optimal; the learner was capped" in text.stdout
    learned = _invoke("plan", "--grid", str(path), "-q")
    assert "value: learner (RTDP, " in learned.stdout and "proven optimal" in learned.stdout


def test_plan_prints_distance_mission_time_and_what_produced_the_value() -> None:
    proc = _invoke("plan", "--grid", str(PAPER), "--method", "exact", "-q")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    dist = next(x for x in lines if x.startswith("distance "))
    assert dist.endswith(" s at 5 m/s") and "mission time about " in dist
    assert lines[-1] == "value: exact (dynamic programming), proven optimal"


def test_check_grid_refuses_a_plan_that_misses_the_end(tmp_path: Path) -> None:
    path = tmp_path / "far.yaml"
    path.write_text(yaml.safe_dump({
        "name": "far", "origin": {"lat_deg": 47.4, "lon_deg": 8.5, "alt_m": 400.0}, "cell_size_m": 10,
        "rows": 6, "cols": 6, "altitude_m": 20, "start": [0, 0], "end": [0, 1],
        "targets": [{"name": "a", "cell": [5, 5]}], "horizon": 6,
    }))
    proc = _run("check", "--grid", str(path))
    assert proc.returncode == 1, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mavsurv: error: far: "), proc.stderr
    assert "the route does not reach the end cell [0,1]" in lines[0] and "no mission built" in lines[0]


@pytest.mark.parametrize(("args", "why"), [
    (["--method", "exact"], "--method exact does not learn"),
    (["--objective", "tour"], "not tour"),
])
def test_max_iterations_where_nothing_learns_is_refused(args: list[str], why: str) -> None:
    proc = _invoke("plan", "--grid", str(PAPER), "--max-iterations", "10", *args)
    assert proc.returncode == 2 and why in proc.stderr, proc.stderr
