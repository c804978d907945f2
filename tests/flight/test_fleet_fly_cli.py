"""``mavsurv fly --grid MAP`` with a fleet: planned by plan_fleet, flown on the emulated fleet, JSON and errors."""

from __future__ import annotations

import json
from pathlib import Path

from click.testing import CliRunner

from mavsurv.cli import main

ROOT = Path(__file__).resolve().parents[2]
YARD = str(ROOT / "tests" / "data" / "fleet" / "yard-fleet-10x10.yaml")
PAPER = str(ROOT / "missions" / "paper-6x6.yaml")
HARBOUR = str(ROOT / "missions" / "harbour-patrol-12x12.yaml")


def _one_line(res, code: int = 2) -> str:
    assert res.exit_code == code, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("mavsurv: error: "), lines
    assert res.stdout == ""
    return lines[0]


def test_fly_a_fleet_json() -> None:
    res = CliRunner().invoke(main, ["fly", "--grid", YARD, "--fleet-method", "split", "--hours", "0.12", "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["plan"]["solver"] == "split"
    assert [d["sysid"] for d in doc["drones"]] == [1, 2, 3]
    assert set(doc["targets"]) == {"gate", "shed", "silo", "tank"}
    for name, row in doc["targets"].items():
        assert row["planned_time_lag_s"] == round(doc["plan"]["time_lags_s"][name], 3)
        assert row["visits"] >= 1
    # every sortie the schedule starts more than 2 sim minutes before the end was flown
    due = {s["sysid"] for s in doc["plan"]["relief"]["sorties"] if s["takeoff_s"] < 0.12 * 3600 - 120}
    assert due and all(doc["drones"][sid - 1]["sorties"] >= 1 for sid in due), due
    assert doc["separation"]["layer_m"] == 5.0 and doc["separation"]["horizontal_min_m"] == 10.0
    assert doc["replan"] is None


def test_fly_a_fleet_losing_a_drone_text() -> None:
    res = CliRunner().invoke(main, ["fly", "--grid", YARD, "--fleet-method", "split", "--hours", "0.2",
                                    "--fail-drone", "2@60"])
    assert res.exit_code == 0, res.output
    out = res.stdout
    assert "re-plan after losing vehicle 2: " in out and "(split)" in out
    assert "after-loss (split), steady state " in out
    assert "drone 2: " in out and "(lost)" in out
    assert "re-planning for 2 vehicles" in res.stderr


def test_fleet_options_refused_in_one_line() -> None:
    run = CliRunner().invoke
    assert "K@T" in _one_line(run(main, ["fly", "--grid", YARD, "--fail-drone", "two@60"]))
    assert "only apply to a fleet" in _one_line(run(main, ["fly", "--grid", HARBOUR, "--hours", "1"]))
    assert "--endurance-s" in _one_line(run(main, ["fly", "--grid", HARBOUR, "--drones", "2"]))
    assert "--view not available for a fleet" in _one_line(run(main, ["fly", "--grid", YARD, "--view"]))
    assert "--fleet-method" in _one_line(run(main, ["fly", "--grid", YARD, "--method", "exact"]))
    assert "no vehicle 9" in _one_line(run(main, ["fly", "--grid", YARD, "--fleet-method", "split",
                                                  "--fail-drone", "9@10", "--hours", "0.1"]))
