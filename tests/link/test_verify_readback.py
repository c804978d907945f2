"""Read-back verification as a real ground station does it: what the autopilot keeps passes, corruption fails.

Missions are the planner's (paper-6x6, exact method) built for each autopilot;
corruptions are injected into the emulator's stored copy (emulator/storage.py),
so the whole path runs: upload -> the vehicle's ACK -> download -> compare.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from mavsurv.emulator.storage import change_item, corrupt_on_store, drop_item, store_as_sent
from mavsurv.errors import VerifyError
from mavsurv.link.vehicle_link import VehicleLink
from mavsurv.mission.builder import MissionOptions, build_mission
from mavsurv.mission.items import MavCmd

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "missions" / "paper-6x6.yaml"


@pytest.fixture(scope="module")
def route():
    from mavsurv.planning.planner import plan
    from mavsurv.survey.survey_map import SurveyMap

    return plan(SurveyMap.from_yaml(PAPER), method="exact", seed=0).route


def _mission(route, autopilot: str):
    # acceptance radius 3.75 m and 2.5 s holds: what ArduCopter cannot keep exactly (facts 1.6a)
    return build_mission(route, MissionOptions(autopilot=autopilot, loop=2, hold_s=2.5, acceptance_radius_m=3.75))


def _first(mission, command: int, *, held: bool = False) -> int:
    return next(it.seq for it in mission.items[1:] if it.command == command and (not held or it.param1 > 0))


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_a_correct_upload_verifies(emulator, route, autopilot: str) -> None:
    mission = _mission(route, autopilot)
    with emulator(autopilot=autopilot) as emu, VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5) as link:
        assert link.upload(mission).verified
        stored = emu.mission()
    wp = _first(mission, MavCmd.NAV_WAYPOINT, held=True)
    if autopilot == "ardupilot":  # what ArduCopter gives back: the lossy record (facts 1.6a)
        assert (stored[wp].param1, stored[wp].param2, stored[wp].frame) == (2.0, 0.0, 3)
        assert stored[-1].command == MavCmd.NAV_LAND and stored[-1].param4 == 1.0
    else:
        assert (stored[wp].param1, stored[wp].param2, stored[wp].frame) == (2.5, 3.75, 6)


def _corruptions(mission):
    wp = _first(mission, MavCmd.NAV_WAYPOINT, held=True)
    jump = _first(mission, MavCmd.DO_JUMP)
    it = mission.items[wp]
    kept_hold = 2.0 if mission.autopilot == "ardupilot" else 2.5  # ArduCopter: whole seconds (uint16)
    target = mission.items[jump].param1
    return {
        "coordinate": (change_item(wp, x=it.x + 50), f"item {wp}: x/y sent {it.x},{it.y}, expected"),
        "command": (change_item(wp, command=int(MavCmd.NAV_LOITER_UNLIM)), f"item {wp}: command sent 16, got 17"),
        "lost item": (drop_item(wp), f"count {len(mission.items)} -> {len(mission.items) - 1}"),
        "jump target": (change_item(jump, param1=target + 1),
                        f"item {jump}: param1 sent {target!r}, expected {target!r}, got {target + 1!r}"),
        "hold time": (change_item(wp, param1=9.0), f"item {wp}: param1 sent 2.5, expected {kept_hold!r}, got 9.0"),
    }


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
@pytest.mark.parametrize("kind", ["coordinate", "command", "lost item", "jump target", "hold time"])
def test_a_corrupted_mission_fails_verification(emulator, route, autopilot: str, kind: str) -> None:
    mission = _mission(route, autopilot)
    corruption, expected = _corruptions(mission)[kind]
    with emulator(autopilot=autopilot) as emu, VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5) as link:
        corrupt_on_store(emu, corruption)
        with pytest.raises(VerifyError) as info:
            link.upload(mission)
        assert f"mission read back from udp {emu.address} differs: {expected}" in str(info.value)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_a_vehicle_that_echoes_exactly_verifies_and_a_corruption_still_fails(emulator, route, autopilot) -> None:
    """An exact echo (a pymavlink/MAVProxy-style vehicle) is never a corruption: NaN land yaw sent, NaN back."""
    mission = _mission(route, autopilot)
    land = mission.items[-1]
    assert land.command == MavCmd.NAV_LAND and land.param4 != land.param4  # NaN yaw
    with emulator(autopilot=autopilot) as emu, VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5) as link:
        store_as_sent(emu)
        assert link.upload(mission).verified
        back = emu.mission()
        assert back[-1].param4 != back[-1].param4  # kept as sent: NaN, where the rule predicts 1.0 or 0.0
        wp = _first(mission, MavCmd.NAV_WAYPOINT, held=True)
        corrupt_on_store(emu, change_item(wp, param2=5.0))
        with pytest.raises(VerifyError) as info:
            link.upload(mission)
    expected = 0.0 if autopilot == "ardupilot" else 3.75  # ArduCopter keeps no acceptance radius
    assert f"item {wp}: param2 sent 3.75, expected {expected!r}, got 5.0" in str(info.value)


def _foreign_mission(autopilot: str):
    """Values another tool's file may carry and mavsurv's own missions never use: a pass radius, a take-off
    pitch, yaws of -90.5 and 450.25, loiter-time flags as 2.0 and -1.0, a land abort altitude."""
    from mavsurv.mission.items import MavFrame, Mission, MissionItem, deg_to_e7

    lat, lon = 47.397742, 8.545594
    g = MavFrame.GLOBAL_RELATIVE_ALT_INT

    def at(seq: int, cmd: int, p: tuple[float, float, float, float], dn: float, z: float) -> MissionItem:
        return MissionItem(seq=seq, command=cmd, frame=g, param1=p[0], param2=p[1], param3=p[2], param4=p[3],
                           x=deg_to_e7(lat + dn), y=deg_to_e7(lon), z=z)

    body = [
        at(0, MavCmd.NAV_TAKEOFF, (15.0, 0.0, 0.0, -90.5), 0.0, 20.25),
        at(1, MavCmd.NAV_WAYPOINT, (1.5, 2.75, 5.0, 450.25), 1e-4, 20.25),
        at(2, MavCmd.NAV_LOITER_TIME, (3.5, 2.0, -5.5, -1.0), 2e-4, 20.25),
        at(3, MavCmd.NAV_LAND, (12.75, 0.0, 0.0, -30.25), 0.0, 0.0),
    ]
    if autopilot == "ardupilot":
        body = [MissionItem(seq=0, frame=MavFrame.GLOBAL, x=deg_to_e7(lat), y=deg_to_e7(lon), z=488.0)] + [
            it.with_seq(it.seq + 1) for it in body]
    return Mission(items=tuple(body), home_lat_deg=lat, home_lon_deg=lon, home_alt_m=488.0, autopilot=autopilot,
                   name="foreign")


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_someone_elses_values_verify_against_what_the_autopilot_keeps(emulator, autopilot) -> None:
    """PX4 zeroes the pass radius and take-off pitch and wraps yaw (mavlink_mission.cpp); ArduPilot keeps
    integers (AP_Mission.cpp): the upload verifies, and what is stored is the lossy record, not the echo."""
    mission = _foreign_mission(autopilot)
    with emulator(autopilot=autopilot) as emu, VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5) as link:
        assert link.upload(mission).verified
        stored = emu.mission()
    first = 1 if autopilot == "ardupilot" else 0
    takeoff, wp, loiter, land = stored[first:]
    if autopilot == "px4":
        assert (takeoff.param1, wp.param3, loiter.param2, loiter.param4, land.param1) == (0.0, 0.0, 1.0, 0.0, 0.0)
        assert (takeoff.param4, wp.param4, land.param4) == (pytest.approx(269.5, abs=1e-4),
                                                            pytest.approx(90.25, abs=1e-4),
                                                            pytest.approx(329.75, abs=1e-4))
    else:
        assert (takeoff.param1, wp.param1, wp.param3, loiter.param1, loiter.param3, land.param4) == (
            15.0, 1.0, 0.0, 3.0, -1.0, -1.0)
