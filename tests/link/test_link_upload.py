"""Mission upload / download / clear over loopback UDP against the emulator: both flavours,
legacy requests, packet loss, NACKs, a vehicle that goes silent, and no vehicle at all."""

from __future__ import annotations

import math
import socket
import threading
import time
from dataclasses import replace

import pytest

from mavsurv.errors import LinkTimeout, MissionRejected
from mavsurv.link import LinkParams, VehicleLink
from mavsurv.link.verify import mission_differences
from mavsurv.mission.items import MavCmd, MavFrame, MissionType


def _same_items(sent, got, home_slot: bool) -> None:
    assert mission_differences(sent, got, home_slot=home_slot, ardupilot=home_slot) == []


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_upload_verify_download_clear(emulator, make_mission, autopilot: str) -> None:
    mission = make_mission(autopilot)
    with emulator(autopilot=autopilot) as emu, VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5) as link:
        assert link.autopilot == autopilot
        assert (link.target_system, link.target_component) == (1, 1)
        seen: list[tuple[int, int]] = []
        res = link.upload(mission, fence=True, progress=lambda d, t: seen.append((d, t)))
        assert res.verified and res.acknowledged
        assert res.counts == {"mission": len(mission.items), "fence": 4}
        total = 2 * (len(mission.items) + 4)
        assert seen[-1] == (total, total)
        # what the vehicle stores, and what we read back
        stored = emu.mission(0)
        assert len(stored) == len(mission.items)
        _same_items(mission.items, stored, home_slot=autopilot == "ardupilot")
        assert [it.x for it in emu.mission(1)] == [it.x for it in mission.fence]
        back = link.download(fence=True)
        assert back.autopilot == autopilot
        _same_items(mission.items, back.items, home_slot=autopilot == "ardupilot")
        assert len(back.fence) == 4 and back.fence[0].mission_type == MissionType.FENCE
        # home: ArduPilot's seq 0, PX4's position telemetry; both are the emulator's home here
        assert (back.home_lat_deg, back.home_lon_deg) == pytest.approx((47.397742, 8.545594), abs=1e-7)
        link.clear()
        home_only = 1 if autopilot == "ardupilot" else 0  # ArduPilot keeps its home slot
        assert len(emu.mission(0)) == home_only and emu.mission(1) == ()
        assert len(link.download_items(MissionType.MISSION)) == home_only


def test_legacy_mission_request_is_answered_with_item_int(emulator, make_mission) -> None:
    mission = make_mission("ardupilot")
    with emulator(autopilot="ardupilot", legacy_requests=True) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5) as link:
        assert link.upload(mission).verified
        assert len(emu.mission()) == len(mission.items)


@pytest.mark.parametrize(("autopilot", "loss", "retries"),
                         [("px4", 0.10, 5), ("ardupilot", 0.15, 5), ("px4", 0.20, 10)])
def test_upload_verifies_through_packet_loss(emulator, make_mission, autopilot: str, loss: float,
                                             retries: int) -> None:
    # 20 % loss each way fails a round trip 36 % of the time: 5 retries would still lose
    # about 1 item exchange in 450, so the 20 % case runs with a larger retry budget.
    mission = make_mission(autopilot, n_waypoints=10)
    home_slot = autopilot == "ardupilot"
    with emulator(autopilot=autopilot, loss=loss, duplicate=0.05, reorder=0.05, seed=3,
                  legacy_requests=home_slot) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10,
                                params=LinkParams(retries=retries)) as link:
        res = link.upload(mission, fence=True)
        assert res.verified
        _same_items(mission.items, emu.mission(0), home_slot=home_slot)
        assert len(emu.mission(1)) == 4


def test_frame_3_readback_and_rounding_are_tolerated(make_mission) -> None:
    m = make_mission("px4")
    six_as_three = {MavFrame.GLOBAL_RELATIVE_ALT_INT: MavFrame.GLOBAL_RELATIVE_ALT}
    got = [replace(it, frame=six_as_three.get(it.frame, it.frame)) for it in m.items]
    assert mission_differences(m.items, got, home_slot=False, ardupilot=False) == []
    bad = list(got)
    bad[2] = replace(bad[2], z=bad[2].z + 1.0)
    assert mission_differences(m.items, bad, home_slot=False, ardupilot=False) == [
        f"item 2: z sent {m.items[2].z!r}, expected {m.items[2].z!r}, got {bad[2].z!r}"
    ]
    # a z off by 1e-5 is no float32 rounding of what was sent: a corruption
    assert mission_differences(m.items, [replace(it, z=it.z + 1e-3) for it in m.items], home_slot=False,
                               ardupilot=False)[0].startswith("item 0: z sent ")
    # PX4 wraps a waypoint's yaw into [0, 360) (mavlink_mission.cpp): -90 comes back as 270, and an exact echo
    # of -90 is also accepted; 271 is neither
    wp = next(it for it in m.items if it.command == MavCmd.NAV_WAYPOINT)
    west = replace(wp, param4=-90.0)
    assert mission_differences([west], [replace(west, param4=270.0)], home_slot=False, ardupilot=False) == []
    assert mission_differences([west], [west], home_slot=False, ardupilot=False) == []
    assert mission_differences([west], [replace(west, param4=271.0)], home_slot=False, ardupilot=False) == [
        f"item {wp.seq}: param4 sent -90.0, expected 270.0, got 271.0"
    ]
    # ArduPilot (facts 1.6a): seq 0 is home (not compared); a Copter waypoint keeps its hold as whole
    # seconds and no acceptance radius; a NAV_LAND's NaN param4 comes back as +1, other NaNs as 0
    a = make_mission("ardupilot", hold_s=2.5)
    back = [replace(a.items[0], x=0, y=0)] + [
        replace(it, frame=MavFrame.GLOBAL_RELATIVE_ALT, param1=float(int(it.param1)), param2=0.0,
                param4=(1.0 if it.command == MavCmd.NAV_LAND else 0.0) if math.isnan(it.param4) else it.param4)
        for it in a.items[1:]
    ]
    assert mission_differences(a.items, back, home_slot=True, ardupilot=True) == []
    assert mission_differences(a.items, back[:-1], home_slot=True, ardupilot=True) == [
        f"count {len(a.items)} -> {len(a.items) - 1}"
    ]
    # an exact echo is accepted too, and the message names sent, expected and got
    assert mission_differences(a.items, a.items, home_slot=True, ardupilot=True) == []
    land = a.items[-1]
    assert land.command == MavCmd.NAV_LAND and math.isnan(land.param4)
    wrong = list(back)
    wrong[-1] = replace(wrong[-1], param4=0.0)
    assert mission_differences(a.items, wrong, home_slot=True, ardupilot=True) == [
        f"item {land.seq}: param4 sent nan, expected 1.0, got 0.0"
    ]


def test_capacity_exceeded_is_no_space(emulator, make_mission) -> None:
    mission = make_mission("px4", n_waypoints=10)
    with emulator(autopilot="px4", capacity=5) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5,
                                params=LinkParams(ready_timeout_s=0.5)) as link:
        with pytest.raises(MissionRejected) as info:
            link.upload(mission)
        assert info.value.result == "MAV_MISSION_NO_SPACE"
        assert "MAV_MISSION_NO_SPACE" in str(info.value) and info.value.exit_code == 1


def test_no_space_while_booting_is_retried(emulator, make_mission) -> None:
    mission = make_mission("ardupilot")
    with emulator(autopilot="ardupilot", busy_s=1.5) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5) as link:
        t0 = time.monotonic()
        assert link.upload(mission).verified
        assert time.monotonic() - t0 >= 0.5  # it had to wait for the vehicle
        assert len(emu.mission()) == len(mission.items)


def test_second_uploader_is_denied(emulator, make_mission) -> None:
    from mavsurv.wire.dialect import mavutil

    mission = make_mission("px4")
    with emulator(autopilot="px4") as emu:
        # another ground station starts an upload and never sends its items
        other = mavutil.mavlink_connection(f"udpout:{emu.address}", source_system=254, source_component=190)
        try:
            other.mav.heartbeat_send(6, 8, 0, 0, 4)
            other.mav.mission_count_send(1, 1, 3, 0)
            other.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST"], blocking=True, timeout=3)
            with VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5) as link, \
                    pytest.raises(MissionRejected, match="MAV_MISSION_DENIED"):
                link.upload(mission)
        finally:
            other.close()


def test_vehicle_gone_mid_upload_is_never_success(emulator, make_mission) -> None:
    mission = make_mission("px4", n_waypoints=30)
    with emulator(autopilot="px4") as emu:
        address = emu.address
        link = VehicleLink.connect(f"udpout:{address}", timeout_s=5)
        stopped = threading.Event()

        def progress(done: int, total: int) -> None:
            if done >= 10 and not stopped.is_set():
                stopped.set()
                emu.stop()  # the vehicle vanishes after 10 items

        with link, pytest.raises(LinkTimeout) as info:
            link.upload(mission, progress=progress)
        assert info.value.op == "mission upload"
        assert info.value.seq is not None and 9 <= info.value.seq < len(mission.items) - 1
        assert f"udp {address}" in str(info.value)
        assert emu.mission(0) == ()  # the half-sent mission was never stored


def test_no_heartbeat_times_out_naming_the_address() -> None:
    # a bound UDP port where nobody answers
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
        t0 = time.monotonic()
        with pytest.raises(LinkTimeout) as info:
            VehicleLink.connect(f"udpout:127.0.0.1:{port}", timeout_s=0.8)
        assert time.monotonic() - t0 < 5
    assert f"udp 127.0.0.1:{port}" in str(info.value)
    assert info.value.op == "heartbeat"


def test_udpin_we_listen_and_the_vehicle_sends_first(emulator, make_mission) -> None:
    # the SITL layout: the vehicle sends to a port where the ground station listens
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    mission = make_mission("px4")
    with emulator(autopilot="px4", remote=("127.0.0.1", port)) as emu, \
            VehicleLink.connect(f"udpin:127.0.0.1:{port}", timeout_s=5) as link:
        assert link.upload(mission).verified
        assert len(emu.mission()) == len(mission.items)


def test_tcp_port_with_no_server_is_one_clean_error() -> None:
    from mavsurv.errors import LinkError

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]  # bound but not listening: connections are refused
        with pytest.raises(LinkError, match=f"cannot open tcp 127.0.0.1:{port}"):
            VehicleLink.connect(f"tcp:127.0.0.1:{port}", timeout_s=1)


def test_px4_yaw_prediction_allows_float32_rounding_only(make_mission) -> None:
    import numpy as np

    wp = next(it for it in make_mission("px4").items if it.command == MavCmd.NAV_WAYPOINT)
    sent = replace(wp, param4=-90.5)
    steps = [float(v) for v in (np.float32(269.5), np.nextafter(np.float32(269.5), np.float32(999)))]
    for v in steps:  # the prediction, and one float32 step off (a fused multiply-add may do that)
        assert mission_differences([sent], [replace(sent, param4=v)], home_slot=False, ardupilot=False) == []
    off = 269.5 + 10 * float(np.spacing(np.float32(269.5)))  # ten steps: not a rounding
    assert mission_differences([sent], [replace(sent, param4=off)], home_slot=False, ardupilot=False) != []
    # a hold time is a plain copy: one float32 step off is a corruption
    up = float(np.nextafter(np.float32(wp.param1 or 1.0), np.float32(999)))
    held = replace(wp, param1=wp.param1 or 1.0)
    assert mission_differences([held], [replace(held, param1=up)], home_slot=False, ardupilot=False) != []
