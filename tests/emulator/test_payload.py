"""The emulated camera and gimbal: ROI turns the reported heading, photos become CAMERA_IMAGE_CAPTURED.

Driven by the independent pymavlink ground station of conftest.py, both flavours.
"""

from __future__ import annotations

import json
import math

import pytest

from mavsurv.emulator.dynamics import Geo
from mavsurv.mission.items import MavCmd, MavFrame, MissionItem, deg_to_e7

from .conftest import HOME

GEO = Geo(lat_deg=HOME[0], lon_deg=HOME[1], alt_m=HOME[2])
ALT_M = 15.0


def _pos(e: float, n: float, **kw) -> dict:
    lat, lon = GEO.to_latlon(e, n)
    return {"x": deg_to_e7(lat), "y": deg_to_e7(lon), **kw}


def _payload_mission(autopilot: str) -> list[MissionItem]:
    """Take off, video on, ROI far north, fly 60 m east (camera on the ROI), photo, ROI off, pitch -30,
    fly 40 m north, video off, RTL."""
    raw: list[dict] = []
    if autopilot == "ardupilot":
        raw.append({"frame": MavFrame.GLOBAL, **_pos(0, 0, z=HOME[2])})
    raw += [
        {"command": MavCmd.NAV_TAKEOFF, **_pos(0, 0, z=ALT_M)},
        {"command": MavCmd.VIDEO_START_CAPTURE, "frame": MavFrame.MISSION},
        {"command": MavCmd.DO_SET_ROI_LOCATION, **_pos(0, 200, z=0.0)},
        {"command": MavCmd.NAV_WAYPOINT, "param2": 2.0, **_pos(60, 0, z=ALT_M)},
        ({"command": MavCmd.DO_DIGICAM_CONTROL, "frame": MavFrame.MISSION, "x": 1, "y": 1}
         if autopilot == "ardupilot" else
         {"command": MavCmd.IMAGE_START_CAPTURE, "frame": MavFrame.MISSION, "param3": 1.0, "param4": 1.0}),
        {"command": MavCmd.DO_SET_ROI_NONE, "frame": MavFrame.MISSION},
        {"command": MavCmd.DO_GIMBAL_MANAGER_PITCHYAW, "frame": MavFrame.MISSION, "param1": -30.0},
        {"command": MavCmd.NAV_WAYPOINT, "param2": 2.0, **_pos(60, 40, z=ALT_M)},
        {"command": MavCmd.VIDEO_STOP_CAPTURE, "frame": MavFrame.MISSION},
        {"command": MavCmd.NAV_RETURN_TO_LAUNCH, "frame": MavFrame.MISSION},
    ]
    return [MissionItem(seq=k, **fields) for k, fields in enumerate(raw)]


def _start(g, autopilot: str) -> None:
    if autopilot == "ardupilot":
        assert g.command(MavCmd.DO_SET_MODE, 1.0, 4.0) == 0  # GUIDED
    assert g.command(MavCmd.COMPONENT_ARM_DISARM, 1.0) == 0
    assert g.command(MavCmd.MISSION_START, 0.0, 0.0) == 0


def _bearing_deg(e0: float, n0: float, e1: float, n1: float) -> float:
    return math.degrees(math.atan2(e1 - e0, n1 - n0)) % 360.0


def _angle_diff(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_roi_heading_photo_video_and_gimbal(emulator, gcs, autopilot, tmp_path):
    log = tmp_path / "emu.jsonl"
    emu = emulator(autopilot=autopilot, speedup=20, log_path=log)
    g = gcs(emu.address)
    items = _payload_mission(autopilot)
    assert g.upload(items) == 0
    _start(g, autopilot)
    first_wp = 4 if autopilot == "ardupilot" else 3
    # On the way east, with the ROI 200 m north of home: the reported heading faces the ROI, not the track.
    s = emu.wait_until(lambda s: s.current_seq == first_wp and s.ground_speed_m_s > 3 and s.rel_alt_m > ALT_M - 1,
                       timeout_s=30)
    assert s.recording and s.roi_latlon is not None
    gp = g.recv("GLOBAL_POSITION_INT", timeout_s=5, cond=lambda m: m.vy > 200)  # flying east at > 2 m/s
    e, n = GEO.to_enu(gp.lat / 1e7, gp.lon / 1e7)
    assert _angle_diff(gp.hdg / 100.0, _bearing_deg(e, n, 0.0, 200.0)) < 5.0
    assert _angle_diff(gp.hdg / 100.0, 90.0) > 20.0  # and not the direction of flight
    assert s.gimbal_pitch_deg < 0  # looking down at the ROI
    # The photo on arrival: one CAMERA_IMAGE_CAPTURED, taken within the acceptance radius of the waypoint.
    cap = g.recv("CAMERA_IMAGE_CAPTURED", timeout_s=30)
    assert cap is not None and (cap.image_index, cap.capture_result) == (1, 1)
    ce, cn = GEO.to_enu(cap.lat / 1e7, cap.lon / 1e7)
    assert math.hypot(ce - 60.0, cn - 0.0) <= 2.0 + 0.5
    assert abs(cap.relative_alt / 1000.0 - ALT_M) <= 1.0
    # ROI cleared: heading follows the track north again; the gimbal holds its commanded pitch.
    s = emu.wait_until(lambda s: s.current_seq == first_wp + 4 and s.ground_speed_m_s > 3, timeout_s=30)
    assert s.roi_latlon is None and s.gimbal_pitch_deg == -30.0 and s.photos == 1
    gp = g.recv("GLOBAL_POSITION_INT", timeout_s=5, cond=lambda m: m.vx > 200)  # flying north
    assert _angle_diff(gp.hdg / 100.0, math.degrees(math.atan2(gp.vy, gp.vx))) < 1.0
    s = emu.wait_until(lambda s: s.landed and not s.armed and s.mission_finished, timeout_s=60)
    assert not s.recording and s.photos == 1
    emu.stop()
    events = [json.loads(line) for line in log.read_text().splitlines()]
    assert [(e["index"], e["seq"]) for e in events if e["event"] == "capture"] == [(1, first_wp + 1)]


def test_interval_free_digicam_without_shoot_takes_no_photo(emulator, gcs):
    # DO_DIGICAM_CONTROL with p5 = 0 (no shoot: e.g. a zoom/focus command) is not a photo.
    emu = emulator(autopilot="ardupilot", speedup=20)
    g = gcs(emu.address)
    items = _payload_mission("ardupilot")
    items[5] = MissionItem(seq=5, frame=MavFrame.MISSION, command=MavCmd.DO_DIGICAM_CONTROL, param2=3.0)
    assert g.upload(items) == 0
    _start(g, "ardupilot")
    s = emu.wait_until(lambda s: s.landed and not s.armed and s.mission_finished, timeout_s=60)
    assert s.photos == 0
