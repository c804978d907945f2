"""The emulated geofence acts on a breach only when enabled, with the configured action and a STATUSTEXT."""

from __future__ import annotations

import math

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.emulator.dynamics import Geo
from mavsurv.mission import formats
from mavsurv.mission.items import MavCmd, MavFrame, Mission, MissionItem, MissionType, deg_to_e7

from .conftest import HOME

GEO = Geo(lat_deg=HOME[0], lon_deg=HOME[1], alt_m=HOME[2])


def _ll(e: float, n: float) -> tuple[int, int]:
    lat, lon = GEO.to_latlon(e, n)
    return deg_to_e7(lat), deg_to_e7(lon)


def _polygon(cmd: int, corners: list[tuple[float, float]], first_seq: int = 0) -> list[MissionItem]:
    out = []
    for k, (e, n) in enumerate(corners):
        x, y = _ll(e, n)
        out.append(MissionItem(seq=first_seq + k, frame=MavFrame.GLOBAL_INT, command=cmd, param1=float(len(corners)),
                               x=x, y=y, mission_type=MissionType.FENCE))
    return out


INCLUSION = _polygon(MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, [(-50, -50), (50, -50), (50, 50), (-50, 50)])
# A no-fly box straddling the track east at 20..30 m, inside the inclusion fence.
EXCLUSION = _polygon(MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION, [(20, -10), (30, -10), (30, 10), (20, 10)], 4)


def _mission(autopilot: str, east_m: float, *, fence_enable_item: bool = False) -> list[MissionItem]:
    items: list[MissionItem] = []
    if autopilot == "ardupilot":
        x, y = _ll(0, 0)
        items.append(MissionItem(seq=0, frame=MavFrame.GLOBAL, x=x, y=y, z=HOME[2]))
    x0, y0 = _ll(0, 0)
    items.append(MissionItem(seq=len(items), command=MavCmd.NAV_TAKEOFF, x=x0, y=y0, z=15.0, param4=math.nan))
    if fence_enable_item:
        items.append(MissionItem(seq=len(items), frame=MavFrame.MISSION, command=MavCmd.DO_FENCE_ENABLE, param1=1.0))
    x1, y1 = _ll(east_m, 0)
    items.append(MissionItem(seq=len(items), command=MavCmd.NAV_WAYPOINT, param2=2.0, x=x1, y=y1, z=15.0))
    items.append(MissionItem(seq=len(items), command=MavCmd.NAV_LAND, x=x1, y=y1, z=0.0))
    return items


def _fly(g, autopilot: str) -> None:
    if autopilot == "ardupilot":
        assert g.command(MavCmd.DO_SET_MODE, 1.0, 4.0) == 0
    assert g.command(MavCmd.COMPONENT_ARM_DISARM, 1.0) == 0
    assert g.command(MavCmd.MISSION_START, 0.0, 0.0) == 0


def _set_param(g, name: str, value: float) -> float:
    g.mav.param_set_send(1, 1, name.encode(), value, 9)
    msg = g.recv("PARAM_VALUE", timeout_s=3, cond=lambda m: m.param_id.rstrip("\x00") == name)
    return float(msg.param_value)


def _breach_texts(g, timeout_s: float) -> list[str]:
    out = []
    while (m := g.recv("STATUSTEXT", timeout_s=timeout_s)) is not None:
        text = m.text.rstrip("\x00")
        if text.startswith("Geofence"):
            out.append((m.severity, text))
            return out
    return out


@pytest.mark.parametrize(("autopilot", "params", "mode", "text"), [
    ("ardupilot", {"FENCE_ENABLE": 1, "FENCE_ACTION": 1}, "RTL", "Geofence breached: returning"),
    ("ardupilot", {"FENCE_ENABLE": 1, "FENCE_ACTION": 4}, "LOITER", "Geofence breached: holding"),
    ("px4", {"GF_ACTION": 3}, "RTL", "Geofence breached: returning"),
    ("px4", {"GF_ACTION": 2}, "LOITER", "Geofence breached: holding"),
])
def test_leaving_the_inclusion_fence_triggers_the_action(emulator, gcs, autopilot, params, mode, text) -> None:
    emu = emulator(autopilot=autopilot, speedup=20)
    g = gcs(emu.address)
    assert g.upload(INCLUSION, mission_type=1) == 0
    assert g.upload(_mission(autopilot, 100.0)) == 0  # the waypoint is 50 m beyond the fence
    for name, value in params.items():
        assert _set_param(g, name, value) == value
    _fly(g, autopilot)
    assert _breach_texts(g, 30) == [(2, text)]  # MAV_SEVERITY_CRITICAL
    s = emu.wait_until(lambda s: s.mode == mode, timeout_s=5)
    e, _n = GEO.to_enu(s.lat_deg, s.lon_deg)
    assert 49.0 < e < 60.0  # caught at the edge, not at the waypoint 100 m out
    if mode == "RTL":
        s = emu.wait_until(lambda s: s.landed and not s.armed, timeout_s=60)
        assert math.hypot(*GEO.to_enu(s.lat_deg, s.lon_deg)) < 2.0
    else:
        s = emu.wait_until(lambda s: s.ground_speed_m_s < 0.1, timeout_s=30)
        # stopped short of the waypoint (100 m): at the edge plus the braking distance from cruise speed
        assert s.mode == mode and s.armed and math.hypot(*GEO.to_enu(s.lat_deg, s.lon_deg)) < 80.0


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_a_fence_that_is_not_enabled_does_not_act(emulator, gcs, autopilot) -> None:
    # Defaults: ArduPilot FENCE_ENABLE=0; PX4 GF_ACTION=1 (a warning, no action).
    emu = emulator(autopilot=autopilot, speedup=40)
    g = gcs(emu.address)
    assert g.upload(INCLUSION + EXCLUSION, mission_type=1) == 0
    assert g.upload(_mission(autopilot, 45.0)) == 0  # through the exclusion box
    _fly(g, autopilot)
    texts = _breach_texts(g, 15)
    assert texts == ([(2, "Geofence breached: report only")] if autopilot == "px4" else [])
    s = emu.wait_until(lambda s: s.landed and not s.armed, timeout_s=60)
    assert abs(GEO.to_enu(s.lat_deg, s.lon_deg)[0] - 45.0) < 2.5  # flew the whole mission


def test_entering_an_exclusion_zone_and_do_fence_enable(emulator, gcs) -> None:
    # ArduPilot with the fence off by parameter, switched on by the mission's DO_FENCE_ENABLE item.
    emu = emulator(autopilot="ardupilot", speedup=20)
    g = gcs(emu.address)
    assert g.upload(INCLUSION + EXCLUSION, mission_type=1) == 0
    assert g.upload(_mission("ardupilot", 45.0, fence_enable_item=True)) == 0
    _fly(g, "ardupilot")
    assert _breach_texts(g, 30) == [(2, "Geofence breached: returning")]
    s = emu.wait_until(lambda s: s.mode == "RTL", timeout_s=5)
    e, _n = GEO.to_enu(s.lat_deg, s.lon_deg)
    assert 19.0 < e < 26.0  # at the exclusion box's west side


def test_upload_fence_enable_cli_reads_back_and_the_vehicle_holds(emulator, tmp_path) -> None:
    inclusion = tuple(INCLUSION)
    mission = Mission(items=tuple(_mission("ardupilot", 100.0)), fence=inclusion, home_lat_deg=HOME[0],
                      home_lon_deg=HOME[1], home_alt_m=HOME[2], autopilot="ardupilot", name="breach")
    plan = tmp_path / "breach.plan"
    formats.write(plan, mission)
    emu = emulator(autopilot="ardupilot", speedup=20)
    res = CliRunner().invoke(main, ["upload", str(plan), "--udp", emu.address, "--fence", "--fence-enable",
                                    "--fence-action", "hold", "--start", "-q"], catch_exceptions=False)
    assert res.exit_code == 0, res.stderr
    assert "fence enabled (FENCE_ACTION=4, FENCE_ENABLE=1)" in res.stdout
    assert emu.nav.geofence.params == {"FENCE_ENABLE": 1.0, "FENCE_ACTION": 4.0}
    s = emu.wait_until(lambda s: s.mode == "LOITER" and s.ground_speed_m_s < 0.1, timeout_s=40)
    assert 49.0 < GEO.to_enu(s.lat_deg, s.lon_deg)[0] < 80.0  # the edge plus the braking distance
    res = CliRunner().invoke(main, ["upload", str(plan), "--udp", emu.address, "--fence-enable"],
                             catch_exceptions=False)
    assert res.exit_code == 2 and "--fence-enable needs --fence" in res.stderr
