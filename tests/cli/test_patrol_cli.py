"""`mavsurv plan --objective tour|patrol` end to end: JSON keys, mission files with the DO_JUMP loop, refusals."""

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
from mavsurv.survey.survey_map import SurveyMap

ROOT = Path(__file__).resolve().parents[2]
HARBOUR = ROOT / "missions" / "harbour-patrol-12x12.yaml"
CAMPUS = ROOT / "missions" / "campus-10x10.yaml"


def test_plan_tour_json_has_the_loop_keys(tmp_path: Path) -> None:
    res = CliRunner().invoke(main, ["plan", "--grid", str(CAMPUS), "--objective", "tour", "--json", "-q"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    loop = [tuple(c) for c in doc["loop"]]
    route = [tuple(c) for c in doc["route"]]
    assert loop[0] == loop[-1]
    i0, i1 = doc["loop_span"]
    assert route[i0:i1 + 1] == loop  # route = take-off leg + one loop + return leg
    smap = SurveyMap.from_yaml(CAMPUS)
    assert route[0] == smap.start and route[-1] == smap.end
    assert doc["lower_bound"] <= doc["loop_length_m"] + 1e-9
    lags = doc["time_lags_s"]
    assert set(lags) == {t.name for t in smap.targets}
    # a tour passes each target once here: every lag is the loop time (distance / speed + holds)
    assert doc["worst_time_lag_s"] == pytest.approx(doc["loop_length_m"] / 5.0 + 5.0 * len(lags), rel=1e-6)
    assert doc["gap"] >= 0


def test_plan_patrol_out_writes_a_do_jump_loop_in_every_format(tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["plan", "--grid", str(HARBOUR), "--method", "exact", "--out", str(out),
                                    "--loop", "3", "--json", "-q"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    assert (out / "route.png").stat().st_size > 0
    route_doc = json.loads((out / "route.json").read_text())
    assert route_doc["loop_span"] == doc["loop_span"]
    n_loop = len(doc["loop"]) - 1
    geo = json.loads((out / "harbour-patrol-12x12.geojson").read_text())
    loops = [f for f in geo["features"] if f["properties"]["featureType"] == "loop"]
    assert len(loops) == 1 and loops[0]["properties"]["repeat"] == 3
    assert len(loops[0]["geometry"]["coordinates"]) == n_loop
    kml = (out / "harbour-patrol-12x12.kml").read_text()
    assert kml.count("Loop: DO_JUMP") == 1 and "repeat 3" in kml
    for suffix in (".plan", ".waypoints"):
        mission = formats.read(str(out / f"harbour-patrol-12x12{suffix}"))
        jumps = [it for it in mission.items if it.command == MavCmd.DO_JUMP]
        assert len(jumps) == 1, suffix
        jump = jumps[0]
        assert jump.param2 == 3
        wp = MavCmd.NAV_WAYPOINT
        block = [it for it in mission.items if jump.param1 <= it.seq < jump.seq and it.command == wp]
        assert len(block) == n_loop  # the repeated block is exactly one loop (payload items aside)
        first = [it for it in mission.items if it.seq < jump.param1 and it.command == wp][-1]
        assert (first.x, first.y) == (block[-1].x, block[-1].y)  # it closes on the loop's first cell


def test_route_json_exports_the_same_loop(tmp_path: Path) -> None:
    out = tmp_path / "o"
    assert CliRunner().invoke(main, ["plan", "--grid", str(HARBOUR), "--out", str(out), "-q"]).exit_code == 0
    res = CliRunner().invoke(main, ["export", str(out / "route.json"), "--format", "wpl", "--loop", "2",
                                    "-o", str(tmp_path / "x.waypoints")])
    assert res.exit_code == 0, res.output
    mission = formats.read(str(tmp_path / "x.waypoints"))
    assert [it.param2 for it in mission.items if it.command == MavCmd.DO_JUMP] == [2]


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mavsurv", *args], capture_output=True, text=True, timeout=240)


def test_route_only_method_refused_for_a_loop() -> None:
    proc = _run("plan", "--grid", str(HARBOUR), "--method", "paper")
    assert proc.returncode == 2
    assert proc.stderr.strip() == ("mavsurv: error: --method paper is for the route objective; "
                                   "patrol takes improved or exact")


def test_forty_targets_refused_for_route_taken_for_tour(tmp_path: Path) -> None:
    data = yaml.safe_load(CAMPUS.read_text())
    data["rows"] = data["cols"] = 20
    data["targets"] = [{"name": f"T{i}", "cell": [2 + i // 8 * 3, 2 + i % 8 * 2]} for i in range(40)]
    data["no_fly"] = []
    p = tmp_path / "big.yaml"
    p.write_text(yaml.safe_dump(data))
    proc = _run("plan", "--grid", str(p), "-q")
    assert proc.returncode == 2 and "field 'targets'" in proc.stderr and "objective route" in proc.stderr
    proc = _run("plan", "--grid", str(p), "--objective", "tour", "--json", "-q")
    assert proc.returncode == 0, proc.stderr
    assert len({tuple(c) for c in json.loads(proc.stdout)["loop"]} & {tuple(t["cell"]) for t in data["targets"]}) == 40


def test_exact_patrol_limit_is_one_line() -> None:
    data = yaml.safe_load(HARBOUR.read_text())
    data["targets"] += [{"name": "x", "cell": [11, 11]}, {"name": "y", "cell": [0, 11]}]
    proc = subprocess.run([sys.executable, "-m", "mavsurv", "plan", "--grid", "/dev/stdin", "--method", "exact"],
                          input=yaml.safe_dump(data), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().startswith("mavsurv: error: the exact patrol search takes at most 6 targets")
