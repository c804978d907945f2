"""``mavsurv watch --fleet FLEET_JSON --replan-on-loss`` against an emulated fleet whose vehicle 2 falls silent.

The fleet (tests/fleet_live.py: the planner's yard fleet on a 150 s battery, 20x) is started by
``upload --fleet --first-sorties-only``; then vehicle 2 falls silent (no HEARTBEAT, nothing) and
``watch`` re-plans the fleet without it, uploads and verifies the new missions and starts them on the
new schedule: the remaining vehicles fly the new loops (read from the emulator's side).
"""

from __future__ import annotations

import math

import pytest
from click.testing import CliRunner
from fleet_live import SPEEDUP, Recorder, emulated, flew_new_loops, flown_names, new_missions, yard150

from mavsurv.cli import main


@pytest.fixture(scope="module")
def fleet_dir(tmp_path_factory):
    return yard150(tmp_path_factory.mktemp("yard150w"))


def test_watch_replans_when_a_vehicle_is_silent_and_the_others_fly_the_new_loops(fleet_dir) -> None:
    out, ff, home, held = fleet_dir
    new = new_missions(ff, lost=2)
    with emulated(ff, home) as fleet, Recorder(fleet) as rec:
        up = CliRunner().invoke(main, ["upload", "--fleet", str(out), "--first-sorties-only", "--udp",
                                       fleet.addresses[0], "--time-scale", str(SPEEDUP), "-q"])
        assert up.exit_code == 0, up.output  # all three started (the spare last)
        fleet.vehicle(2).muted_until_s = math.inf  # silent from now on
        res = CliRunner().invoke(main, ["watch", "--fleet", str(out / "fleet.json"), "--replan-on-loss",
                                        "--heartbeat-timeout-s", "4", "--max-replans", "1", "--hours", "0.08",
                                        "--time-scale", str(SPEEDUP), "--udp", fleet.addresses[0]])
    assert res.exit_code == 11, res.output  # the lost vehicle counts as failed
    lines = res.stdout.splitlines()
    assert lines[0].startswith("vehicle 2: no HEARTBEAT (")
    assert lines[1].startswith("vehicle 2 is lost at ") and lines[1].endswith("re-planning for 2 vehicles")
    assert any(ln.startswith("re-plan: 2 drones + 0 spares by split in ") for ln in lines), lines
    assert not any(ln.startswith("vehicle 2 took off") for ln in lines)
    flew_new_loops(rec, new, (1, 3))
    assert flown_names(rec, held)[2] == ["yard-d2"]  # vehicle 2 was never given anything new
    assert "mavsurv: error: sysid 2 (at " in res.stderr and "lost: no HEARTBEAT within 4 s (wall) of connecting" in res.stderr


def test_replan_on_loss_needs_a_fleet() -> None:
    res = CliRunner().invoke(main, ["watch", "--replan-on-loss", "--udp", "127.0.0.1:9"])
    assert res.exit_code == 2
    assert "--replan-on-loss needs --fleet FLEET_JSON" in res.stderr
