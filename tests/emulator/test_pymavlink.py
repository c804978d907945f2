"""pymavlink as a ground station against the emulator over loopback UDP."""

from __future__ import annotations

import math
import time

import pytest

from mavsurv.mission.items import MavCmd, MavFrame, MissionItem, deg_to_e7
from mavsurv.mission.storage import stored_item
from mavsurv.wire.dialect import mavlink, mavutil

pytestmark = pytest.mark.timeout(60)
HOME_LAT, HOME_LON = 47.397742, 8.545594


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_upload_download_and_fly_to_the_end(autopilot, emulator, gcs, square, same):
    emu = emulator(autopilot=autopilot, speedup=100)
    g = gcs(emu.address)
    assert g.hb.autopilot == (12 if autopilot == "px4" else 3)
    assert g.hb.type == mavlink.MAV_TYPE_QUADROTOR
    items = square(autopilot)
    assert g.upload(items) == 0
    stored = emu.mission()
    back = g.download()
    assert len(back) == len(items) == len(stored)
    first = 1 if autopilot == "ardupilot" else 0
    # what the autopilot keeps of each item (mission/storage.py, inferred from AP_Mission.cpp / mavlink_mission.cpp)
    kept = [stored_item(it, autopilot) for it in items]
    assert all(same(a, b) for a, b in zip(kept[first:], back[first:], strict=True))
    if autopilot == "ardupilot":
        assert back[0].command == MavCmd.NAV_WAYPOINT and back[0].x == deg_to_e7(HOME_LAT)
    # MISSION_CURRENT.total excludes ArduPilot's home slot.
    mc = g.recv("MISSION_CURRENT", timeout_s=3)
    assert mc.total == len(items) - first
    if autopilot == "ardupilot":
        assert g.command(176, 1, 4) == 0  # GUIDED
    assert g.command(400, 1) == 0
    assert g.command(300, 0, 0) == 0
    reached: list[int] = []
    t_end = time.monotonic() + 30
    last_boot_ms = 0
    while time.monotonic() < t_end:
        m = g.recv(["MISSION_ITEM_REACHED", "GLOBAL_POSITION_INT", "HEARTBEAT"], timeout_s=1)
        if m is None:
            continue
        if m.get_type() == "MISSION_ITEM_REACHED":
            reached.append(m.seq)
        elif m.get_type() == "GLOBAL_POSITION_INT":
            assert m.time_boot_ms >= last_boot_ms
            last_boot_ms = m.time_boot_ms
        elif (
            m.get_type() == "HEARTBEAT"
            and not m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
            and reached
            and reached[-1] == len(items) - 1
        ):
            break
    assert reached == list(range(first, len(items)))
    s = emu.snapshot()
    assert s.landed and not s.armed and s.mission_finished
    # time_boot_ms is simulated time: the flight physically needs > 30 s (160 m at 10 m/s,
    # 15 m up at 3 m/s and down at 1.5 m/s), far more than the real seconds the test takes.
    assert 30.0 < last_boot_ms / 1000.0 <= s.sim_time_s + 1e-3
    assert emu.errors == 0


def test_heartbeat_modes_decode_with_pymavlink(emulator, gcs):
    emu = emulator(autopilot="px4", speedup=10)
    g = gcs(emu.address)
    assert mavutil.mode_string_v10(g.hb) == "LOITER"
    g.upload([MissionItem(seq=0, command=MavCmd.NAV_TAKEOFF, x=deg_to_e7(HOME_LAT), y=deg_to_e7(HOME_LON), z=10)])
    assert g.command(176, 1, 4, 4) == 0
    hb = g.recv("HEARTBEAT", timeout_s=3, cond=lambda m: mavutil.mode_string_v10(m) == "MISSION")
    assert hb is not None and hb.custom_mode == 0x04040000
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    emu2 = emulator(autopilot="ardupilot", speedup=10)
    g2 = gcs(emu2.address)
    assert mavutil.mode_string_v10(g2.hb) == "STABILIZE"
    g2.conn.set_mode_apm(4)  # GUIDED via pymavlink's own helper
    hb = g2.recv("HEARTBEAT", timeout_s=3, cond=lambda m: m.custom_mode == 4)
    assert mavutil.mode_string_v10(hb) == "GUIDED"
    assert g2.command(400, 1) == 0
    hb = g2.recv("HEARTBEAT", timeout_s=3, cond=lambda m: m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    assert hb is not None


def test_fence_and_rally_upload_and_download(emulator, gcs, same):
    emu = emulator(speedup=10)
    g = gcs(emu.address)
    fence = [
        MissionItem(
            seq=i,
            frame=MavFrame.GLOBAL_INT,
            command=MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            param1=4,
            x=deg_to_e7(HOME_LAT + dy),
            y=deg_to_e7(HOME_LON + dx),
            mission_type=1,
        )
        for i, (dy, dx) in enumerate([(-1e-3, -1e-3), (-1e-3, 1e-3), (1e-3, 1e-3), (1e-3, -1e-3)])
    ]
    rally = [
        MissionItem(
            seq=0,
            frame=MavFrame.GLOBAL_RELATIVE_ALT_INT,
            command=MavCmd.NAV_RALLY_POINT,
            x=deg_to_e7(HOME_LAT),
            y=deg_to_e7(HOME_LON + 5e-4),
            z=30.0,
            mission_type=2,
        )
    ]
    assert g.upload(fence, mission_type=1) == 0
    assert g.upload(rally, mission_type=2) == 0
    assert all(same(a, b) for a, b in zip(fence, g.download(mission_type=1), strict=True))
    assert all(same(a, b) for a, b in zip(rally, g.download(mission_type=2), strict=True))
    assert emu.mission(0) == ()
    g.mav.mission_clear_all_send(1, 1, 255)
    ack = g.recv("MISSION_ACK", timeout_s=2)
    assert ack.type == 0 and emu.mission(1) == () and emu.mission(2) == ()


def test_legacy_requests_option_and_legacy_download(emulator, gcs, square, same):
    emu = emulator(autopilot="ardupilot", speedup=10, legacy_requests=True)
    g = gcs(emu.address)
    items = square("ardupilot")
    g.drain()
    g.mav.mission_count_send(1, 1, len(items), 0)
    req = g.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT"], timeout_s=2)
    assert req.get_type() == "MISSION_REQUEST"
    assert g.upload(items) == 0
    back = g.download(legacy=True)
    kept = [stored_item(it, "ardupilot") for it in items]
    assert all(same(a, b) for a, b in zip(kept[1:], back[1:], strict=True))


def test_legacy_mission_item_with_float_degrees_is_accepted(emulator, gcs):
    emu = emulator(speedup=10)
    g = gcs(emu.address)
    g.mav.mission_count_send(1, 1, 1, 0)
    req = g.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST"], timeout_s=2)
    assert req.seq == 0
    g.mav.mission_item_send(1, 1, 0, 3, 16, 0, 1, 0, 0, 0, math.nan, HOME_LAT + 1e-3, HOME_LON, 20.0, 0)
    ack = g.recv("MISSION_ACK", timeout_s=2)
    assert ack.type == 0
    # float32 degrees carry ~0.4 m at this latitude: within 50 degE7 of the intended point.
    assert abs(emu.mission()[0].x - deg_to_e7(HOME_LAT + 1e-3)) <= 50


def test_set_current_by_message_and_command(emulator, gcs, square):
    emu = emulator(speedup=10)
    g = gcs(emu.address)
    g.upload(square("px4"))
    g.mav.mission_set_current_send(1, 1, 3)
    mc = g.recv("MISSION_CURRENT", timeout_s=2, cond=lambda m: m.seq == 3)
    assert mc is not None and emu.snapshot().current_seq == 3
    assert g.command(224, 2, 0) == 0
    assert g.recv("MISSION_CURRENT", timeout_s=2, cond=lambda m: m.seq == 2) is not None
    assert g.command(224, 99, 0) == mavlink.MAV_RESULT_DENIED
    assert emu.snapshot().current_seq == 2


def test_messages_for_other_systems_are_ignored(emulator, gcs, square):
    emu = emulator(speedup=10)
    g = gcs(emu.address)
    g.mav.command_long_send(7, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)  # arm system 7
    g.mav.mission_count_send(7, 1, 3, 0)
    assert g.recv(["COMMAND_ACK", "MISSION_REQUEST_INT"], timeout_s=0.5) is None
    assert not emu.snapshot().armed


def test_commands_params_autopilot_version_and_ftp(emulator, gcs):
    emu = emulator(autopilot="ardupilot", speedup=10)
    g = gcs(emu.address)
    assert g.command(31000) == mavlink.MAV_RESULT_UNSUPPORTED
    assert g.command(22, 0, 0, 0, 0, 0, 0, 10) == mavlink.MAV_RESULT_DENIED  # takeoff while disarmed
    g.mav.command_long_send(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0)
    av = g.recv("AUTOPILOT_VERSION", timeout_s=2)
    assert av.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert av.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert av.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    g.mav.param_request_list_send(1, 1)
    names = set()
    while (m := g.recv("PARAM_VALUE", timeout_s=0.5)) is not None:
        names.add(m.param_id)
    assert {"WPNAV_SPEED", "WPNAV_RADIUS", "RTL_ALT"} <= names
    g.mav.param_set_send(1, 1, b"WPNAV_SPEED", 1200.0, 9)
    pv = g.recv("PARAM_VALUE", timeout_s=2, cond=lambda m: m.param_id == "WPNAV_SPEED")
    assert pv.param_value == pytest.approx(1200.0)
    assert emu.nav.params.cruise_speed_m_s == pytest.approx(12.0)
    g.mav.param_request_read_send(1, 1, b"WPNAV_RADIUS", -1)
    assert g.recv("PARAM_VALUE", timeout_s=2, cond=lambda m: m.param_id == "WPNAV_RADIUS") is not None
    # MAVLink FTP: open a metadata file -> NAK FileNotFound, so clients move on at once.
    req = bytearray(251)
    req[0:2] = (7).to_bytes(2, "little")
    req[3] = 4  # OpenFileRO
    req[4] = 12
    req[12:24] = b"@PARAM/param"
    g.mav.file_transfer_protocol_send(0, 1, 1, list(req))
    ftp = g.recv("FILE_TRANSFER_PROTOCOL", timeout_s=2)
    payload = bytes(ftp.payload)
    assert int.from_bytes(payload[0:2], "little") == 8
    assert payload[3] == 129 and payload[5] == 4 and payload[12] == 10  # NAK, req OpenFileRO, FileNotFound


def test_set_message_interval_changes_the_stream_rate(emulator, gcs):
    emu = emulator(speedup=1)
    g = gcs(emu.address)
    assert g.command(511, 33, -1) == 0  # stop GLOBAL_POSITION_INT
    g.drain()
    assert g.recv("GLOBAL_POSITION_INT", timeout_s=1.0) is None
    assert g.command(511, 33, 50_000) == 0  # every 50 ms of simulated time
    stamps = []
    while len(stamps) < 15:
        m = g.recv("GLOBAL_POSITION_INT", timeout_s=2.0)
        assert m is not None
        stamps.append(m.time_boot_ms)
    gaps = sorted(b - a for a, b in zip(stamps, stamps[1:], strict=False))
    # Spacing in the vehicle's own (simulated) clock: 50 ms, give or take one loop tick.
    assert 40 <= gaps[len(gaps) // 2] <= 75


def test_event_log_is_json_lines(tmp_path, emulator, gcs, square):
    import json

    log = tmp_path / "emu.jsonl"
    emu = emulator(speedup=50, log_path=log)
    g = gcs(emu.address)
    assert g.upload(square("px4")) == 0
    emu.stop()
    events = [json.loads(line) for line in log.read_text().splitlines()]
    names = [e["event"] for e in events]
    assert names[0] == "start" and names[-1] == "stop" and "uploaded" in names
    assert all("t_sim_s" in e for e in events)


def test_command_int_is_handled_like_command_long(emulator, gcs):
    emu = emulator(autopilot="px4", speedup=20)
    g = gcs(emu.address)
    assert g.command(400, 1) == 0
    g.mav.command_int_send(1, 1, 6, 22, 0, 0, 0, 0, 0, math.nan, 0, 0, 12.0)  # NAV_TAKEOFF to 12 m
    ack = g.recv("COMMAND_ACK", timeout_s=2, cond=lambda m: m.command == 22)
    assert ack.result == 0
    s = emu.wait_until(lambda s: s.mode == "LOITER" and s.rel_alt_m > 11, timeout_s=10)
    assert s.armed and not s.landed
    g.mav.command_int_send(1, 1, 2, 20, 0, 0, 0, 0, 0, 0, 0, 0, 0)  # RTL
    assert g.recv("COMMAND_ACK", timeout_s=2, cond=lambda m: m.command == 20).result == 0
    emu.wait_until(lambda s: s.landed and not s.armed, timeout_s=20)


def test_prearm_delay_and_startup_busy_period(emulator, gcs, square):
    emu = emulator(autopilot="ardupilot", speedup=10, busy_s=2.0, prearm_s=2.0)
    g = gcs(emu.address)
    items = square("ardupilot")
    assert g.upload(items) == int(mavlink.MAV_MISSION_NO_SPACE)
    assert g.command(400, 1) == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    time.sleep(max(0.0, 2.05 - emu.real_elapsed_s))
    assert g.upload(items) == 0
    assert g.command(400, 1) == 0


def test_partial_lists_are_refused_not_ignored(emulator, gcs):
    emu = emulator(autopilot="ardupilot", speedup=10)
    g = gcs(emu.address)
    g.mav.mission_write_partial_list_send(1, 1, 1, 2, 0)
    ack = g.recv("MISSION_ACK", timeout_s=2)
    assert ack.type == mavlink.MAV_MISSION_UNSUPPORTED


def test_ping_and_timesync_requests_are_answered(emulator, gcs):
    emu = emulator(speedup=10)
    g = gcs(emu.address)
    g.mav.ping_send(123456, 7, 0, 0)
    pong = g.recv("PING", timeout_s=2)
    assert (pong.time_usec, pong.seq, pong.target_system) == (123456, 7, 255)
    g.mav.timesync_send(0, 42)
    ts = g.recv("TIMESYNC", timeout_s=2, cond=lambda m: m.ts1 == 42)
    assert ts.tc1 > 0
