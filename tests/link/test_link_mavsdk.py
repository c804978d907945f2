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
        address = emu.address
        link.upload(mission)
        link.start(arm_timeout_s=15, status=lines.append)
        assert emu.snapshot().armed
    assert lines, "the refusals were not reported"
    # the vehicle's own reason (its STATUSTEXT, through MAVSDK's Telemetry), once: it does not change
    assert lines == [f"waiting for ArduPilot at udp {address} to be ready to arm (PreArm: system not ready)…"], lines


def test_mavsdk_arming_gives_up_with_the_vehicles_reason(emulator, make_mission) -> None:
    with emulator(autopilot="px4", prearm_s=60.0) as emu, \
            MavsdkLink.connect(f"udpout:{emu.address}", timeout_s=10) as link:
        link.upload(make_mission("px4"))
        with pytest.raises(CommandRejected) as info:
            link.start(arm_timeout_s=1.5)
        assert not emu.snapshot().armed
    assert info.value.command == "arm" and info.value.result.startswith("MAVSDK ")
    # PX4's reason arrives in two STATUSTEXT chunks; MAVSDK joins them, we strip PX4's trailing tab
    assert str(info.value).endswith(": Arming denied: Resolve system health failures first (not ready after 1.5 s)")


def test_mavsdk_start_is_retried_on_a_fresh_mission_and_disarms_when_it_fails(emulator, make_mission) -> None:
    with emulator(autopilot="px4", speedup=20, mission_settle_s=1.5) as emu, \
            MavsdkLink.connect(f"udpout:{emu.address}", timeout_s=10) as link:
        link.upload(make_mission("px4"), verify=False)
        link.start(arm_timeout_s=10)
        assert emu.wait_until(lambda s: s.armed and s.mode == "MISSION", timeout_s=5).armed
    with emulator(autopilot="px4", speedup=20, mission_settle_s=60.0) as emu, \
            MavsdkLink.connect(f"udpout:{emu.address}", timeout_s=10) as link:
        link.upload(make_mission("px4"))
        with pytest.raises(CommandRejected) as info:
            link.start(arm_timeout_s=10, start_retry_s=0.6)
        assert emu.wait_until(lambda s: not s.armed, timeout_s=3).armed is False
    assert str(info.value).startswith("vehicle refused start mission with MAVSDK DENIED")
    assert str(info.value).endswith("the vehicle was disarmed again")


def test_mavsdk_set_param_reads_back(emulator) -> None:
    with emulator(autopilot="ardupilot") as emu, MavsdkLink.connect(f"udpout:{emu.address}", timeout_s=10) as link:
        assert link.set_param("WPNAV_RADIUS", 375.0) == 375.0
        assert emu.nav.params.acceptance_radius_m == 3.75
