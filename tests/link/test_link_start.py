"""Arming and starting a mission as each autopilot needs it, with pre-arm refusals retried."""

from __future__ import annotations

import pytest

from mavsurv.errors import CommandRejected
from mavsurv.link.vehicle_link import VehicleLink


@pytest.mark.parametrize(("autopilot", "mode"), [("px4", "MISSION"), ("ardupilot", "AUTO")])
def test_start_arms_and_flies_the_mission(emulator, make_mission, autopilot: str, mode: str) -> None:
    mission = make_mission(autopilot)
    with emulator(autopilot=autopilot, speedup=20) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5) as link:
        link.upload(mission)
        link.start(arm_timeout_s=5)
        state = emu.wait_until(lambda s: len(s.reached_seqs) >= 2, timeout_s=20)
        assert state.armed and state.mode == mode
        first = 1 if autopilot == "ardupilot" else 0  # ArduPilot starts after its home slot
        assert state.reached_seqs[:2] == (first, first + 1)


def test_prearm_refusals_are_retried_and_reported(emulator, make_mission) -> None:
    mission = make_mission("ardupilot")
    lines: list[str] = []
    with emulator(autopilot="ardupilot", speedup=20, prearm_s=2.0) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5) as link:
        link.upload(mission)
        link.start(arm_timeout_s=15, status=lines.append)
        assert emu.snapshot().armed
    assert lines, "the refusals were not reported"
    assert all(line.startswith("arming refused (MAV_RESULT_") for line in lines)
    # the vehicle's own reason (its STATUSTEXT) is shown
    assert all("PreArm" in line for line in lines), lines


def test_arming_gives_up_at_the_timeout_with_the_reason(emulator, make_mission) -> None:
    mission = make_mission("px4")
    with emulator(autopilot="px4", prearm_s=60.0) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5) as link:
        link.upload(mission)
        with pytest.raises(CommandRejected) as info:
            link.start(arm_timeout_s=1.5)
        assert info.value.command == "arm"
        assert info.value.result.startswith("MAV_RESULT_")
        assert not emu.snapshot().armed
