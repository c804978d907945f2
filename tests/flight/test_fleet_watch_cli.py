"""``mavsurv watch --fleet FLEET_JSON --replan-on-loss`` against an emulated fleet whose vehicle 2 is silent."""

from __future__ import annotations

import math

from click.testing import CliRunner
from fleet_hand import hand_plan

from mavsurv.cli import main
from mavsurv.emulator.fleet import EmulatedFleet
from mavsurv.mission.fleet_files import write_fleet_outputs


def test_watch_replans_when_a_vehicle_is_silent(tmp_path) -> None:
    smap, plan = hand_plan()
    write_fleet_outputs(plan, smap, tmp_path)
    with EmulatedFleet(3, speedup=1.0) as fleet:
        fleet.vehicle(2).muted_until_s = math.inf  # never heard: lost after the timeout
        res = CliRunner().invoke(main, ["watch", "--fleet", str(tmp_path / "fleet.json"), "--replan-on-loss",
                                        "--heartbeat-timeout-s", "2", "--max-replans", "1",
                                        "--udp", fleet.addresses[0]])
        assert res.exit_code == 0, res.output
        lines = res.stdout.splitlines()
        assert lines[0].startswith("vehicle 2 lost (no HEARTBEAT for ")
        assert "re-planned 2 drones + 0 spares" in lines[0] and "(split)" in lines[0]
        assert lines[1:] == ["  vehicle 1: new mission uploaded and verified",
                             "  vehicle 3: new mission uploaded and verified"]
        assert fleet.mission(1) and fleet.mission(3) and not fleet.mission(2)


def test_replan_on_loss_needs_a_fleet() -> None:
    res = CliRunner().invoke(main, ["watch", "--replan-on-loss", "--udp", "127.0.0.1:9"])
    assert res.exit_code == 2
    assert "--replan-on-loss needs --fleet FLEET_JSON" in res.stderr
