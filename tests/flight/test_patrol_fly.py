"""`mavsurv fly --loop N`: the emulator's measured revisit intervals match the plan's time lags within 2 %.

The plan predicts cruise speed plus holds; the emulator flies through waypoints without a hold and slows only
for turns (docs/emulator.md), so the loops fly within 2 % of plan (measured 1.1-1.9 %, docs/patrol.md).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HARBOUR = ROOT / "missions" / "harbour-patrol-12x12.yaml"
ESTATE = ROOT / "missions" / "estate-50x50.yaml"


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_fly_patrol_loops_revisits_within_2pct_of_plan(autopilot: str, tmp_path: Path) -> None:
    plan = subprocess.run([sys.executable, "-m", "mavsurv", "plan", "--grid", str(HARBOUR), "--json", "-q"],
                          capture_output=True, text=True, timeout=240, check=True)
    planned = json.loads(plan.stdout)["time_lags_s"]
    proc = subprocess.run(
        [sys.executable, "-m", "mavsurv", "fly", "--grid", str(HARBOUR), "--objective", "patrol", "--loop", "2",
         "--autopilot", autopilot, "--speedup", "100", "--json", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    loops = doc["loops"]
    assert loops["count"] == 3  # the loop flown once plus two DO_JUMP repeats
    for name, lag_s in planned.items():
        row = loops["targets"][name]
        assert row["planned_time_lag_s"] == pytest.approx(lag_s, abs=1e-3)
        assert row["intervals"] >= 2  # every target passed again in loops 2 and 3
        assert row["max_revisit_s"] == pytest.approx(lag_s, rel=0.02), name
    # the heavy fuel pier is visited more often than the light crane
    assert doc["targets"]["fuel-pier"]["visits"] > doc["targets"]["crane"]["visits"]
    assert (tmp_path / "patrol.png").stat().st_size > 0


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_estate_tour_loop_flies_within_2pct_of_plan(autopilot: str, tmp_path: Path) -> None:
    """10 m cells with a waypoint per cell: stopping at each (the old emulator) made the loop 5 % longer."""
    plan = subprocess.run([sys.executable, "-m", "mavsurv", "plan", "--grid", str(ESTATE), "--json", "-q"],
                          capture_output=True, text=True, timeout=240, check=True)
    loop_s = json.loads(plan.stdout)["loop_time_s"]
    proc = subprocess.run(
        [sys.executable, "-m", "mavsurv", "fly", "--grid", str(ESTATE), "--loop", "1", "--autopilot", autopilot,
         "--speedup", "100", "--json", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    loops = json.loads(proc.stdout)["loops"]
    assert loops["count"] == 2
    for name, row in loops["targets"].items():
        assert row["planned_time_lag_s"] == pytest.approx(loop_s, abs=1e-3)  # a tour: every lag is the loop
        assert row["intervals"] >= 1
        assert row["max_revisit_s"] == pytest.approx(loop_s, rel=0.02), name
        assert row["max_revisit_s"] > loop_s  # the 16 holds' braking and re-acceleration cost time
