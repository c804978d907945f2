"""The MAVSDK backend (MAVSDK-Python 4.x MissionRaw) against the emulator: same results as ours."""

from __future__ import annotations

import pytest

from mavsurv.errors import CommandRejected, MissionRejected
from mavsurv.link import LinkParams
from mavsurv.link.mavsdk_backend import MavsdkLink
from mavsurv.link.verify import mission_differences


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_mavsdk_upload_verify_and_start(emulator, make_mission, autopilot: str) -> None:
    mission = make_mission(autopilot)
    with emulator(autopilot=autopilot, speedup=20) as emu, \
            MavsdkLink.connect(f"udpout:{emu.address}", timeout_s=10) as link:
        assert link.autopilot == autopilot
        res = link.upload(mission, fence=True)
        assert res.verified and res.counts == {"mission": len(mission.items), "fence": 4}
        home_slot = autopilot == "ardupilot"
        assert mission_differences(mission.items, emu.mission(0), home_slot=home_slot, ardupilot=home_slot) == []
        assert len(link.download_items(1)) == 4
        link.start(arm_timeout_s=10)
        state = emu.wait_until(lambda s: bool(s.reached_seqs), timeout_s=20)
        assert state.armed and state.mode in ("MISSION", "AUTO")


def test_mavsdk_no_space_is_named_like_ours(emulator, make_mission) -> None:
    mission = make_mission("px4", n_waypoints=10)
    with emulator(autopilot="px4", capacity=4) as emu, \
            MavsdkLink.connect(f"udpout:{emu.address}", timeout_s=10, params=LinkParams(ready_timeout_s=0.5)) as link, \
            pytest.raises(MissionRejected) as info:
        link.upload(mission)
    assert info.value.result == "MAV_MISSION_NO_SPACE"


def test_mavsdk_prearm_refusals_show_the_vehicles_reason(emulator, make_mission) -> None:
    mission = make_mission("ardupilot")
    lines: list[str] = []
    with emulator(autopilot="ardupilot", speedup=20, prearm_s=3.0) as emu, \
            MavsdkLink.connect(f"udpout:{emu.address}", timeout_s=10) as link:
        link.upload(mission)
        link.start(arm_timeout_s=15, status=lines.append)
        assert emu.snapshot().armed
    assert lines, "the refusals were not reported"
    # the vehicle's own reason (its STATUSTEXT, through MAVSDK's Telemetry) beside MAVSDK's result
    assert all(line == "arming refused (MAVSDK COMMAND_DENIED): PreArm: system not ready; retrying"
               for line in lines), lines


def test_mavsdk_arming_gives_up_with_the_vehicles_reason(emulator, make_mission) -> None:
    with emulator(autopilot="px4", prearm_s=60.0) as emu, \
            MavsdkLink.connect(f"udpout:{emu.address}", timeout_s=10) as link:
        link.upload(make_mission("px4"))
        with pytest.raises(CommandRejected) as info:
            link.start(arm_timeout_s=1.5)
        assert not emu.snapshot().armed
    assert info.value.command == "arm" and info.value.result.startswith("MAVSDK ")
    assert str(info.value).endswith(": PreArm: system not ready")
