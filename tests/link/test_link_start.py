"""Arming and starting a mission as each autopilot needs it, on a vehicle that has just booted.

The emulator plays a fresh autopilot (emulator/readiness.py, facts §1.6b): arming
refused until its pre-arm checks pass (SYS_STATUS pre-arm bit clear meanwhile,
PX4's reason in two STATUSTEXT chunks), a new PX4 mission not startable at once,
and PX4's UDP link locking onto its first peer.
"""

from __future__ import annotations

import socket
import time

import pytest

from mavsurv.errors import CommandRejected, LinkTimeout
from mavsurv.link import LinkParams
from mavsurv.link.vehicle_link import VehicleLink

PX4_REASON = "Arming denied: Resolve system health failures first"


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


@pytest.mark.parametrize(("autopilot", "reason"), [("px4", PX4_REASON), ("ardupilot", "PreArm: system not ready")])
def test_start_waits_for_the_prearm_check_with_the_joined_reason(emulator, make_mission, autopilot, reason) -> None:
    mission = make_mission(autopilot)
    lines: list[str] = []
    with emulator(autopilot=autopilot, speedup=20, prearm_s=2.5) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5) as link:
        address = emu.address
        link.upload(mission)
        assert link.prearm_healthy() in (False, None)  # SYS_STATUS says: not yet
        t0 = time.monotonic()
        link.start(arm_timeout_s=30, status=lines.append)
        assert time.monotonic() - t0 < 10
        assert emu.snapshot().armed and emu.real_elapsed_s >= 2.5
        assert link.prearm_healthy() is True
    label = "PX4" if autopilot == "px4" else "ArduPilot"
    # one line (the reason does not change): the whole STATUSTEXT, its chunks joined, no trailing tab
    assert lines == [f"waiting for {label} at udp {address} to be ready to arm ({reason})…"], lines
    assert "pre-arm checks not passed" not in lines[0]


def test_statustext_chunks_are_joined_and_stripped(emulator, make_mission) -> None:
    with emulator(autopilot="px4", prearm_s=60.0) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5) as link:
        assert link.command(400, [1.0]) == 1  # MAV_RESULT_TEMPORARILY_REJECTED
        deadline = time.monotonic() + 5
        while PX4_REASON not in link.statustexts and time.monotonic() < deadline:
            link.recv(["STATUSTEXT"], timeout_s=0.5)
        assert link.statustexts[-1] == PX4_REASON  # not "t\t", the last 50-character chunk alone


def test_arming_gives_up_at_the_ready_timeout_with_the_reason(emulator, make_mission) -> None:
    mission = make_mission("px4")
    with emulator(autopilot="px4", prearm_s=60.0) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5) as link:
        link.upload(mission)
        with pytest.raises(CommandRejected) as info:
            link.start(arm_timeout_s=1.5)
        assert info.value.command == "arm"
        assert info.value.result == "MAV_RESULT_TEMPORARILY_REJECTED"
        assert f": {PX4_REASON} (not ready after 1.5 s)" in str(info.value)
        assert not emu.snapshot().armed


def test_a_fresh_px4_mission_start_is_retried(emulator, make_mission) -> None:
    lines: list[str] = []
    with emulator(autopilot="px4", speedup=20, mission_settle_s=1.5) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5) as link:
        link.upload(make_mission("px4"), verify=False)  # no read-back: the start follows the ACK at once
        link.start(arm_timeout_s=5, status=lines.append)
        state = emu.wait_until(lambda s: s.mode == "MISSION" and s.armed, timeout_s=5)
        assert state.armed
    assert lines == ["mission start refused (MAV_RESULT_TEMPORARILY_REJECTED); retrying for 5 s"]


def test_a_start_that_finally_fails_disarms_the_vehicle(emulator, make_mission) -> None:
    with emulator(autopilot="px4", speedup=20, mission_settle_s=60.0) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5) as link:
        link.upload(make_mission("px4"))
        with pytest.raises(CommandRejected) as info:
            link.start(arm_timeout_s=5, start_retry_s=0.6)
        assert emu.snapshot().armed is False  # not left armed on the ground
        assert str(info.value) == ("vehicle refused set mode AUTO.MISSION with MAV_RESULT_TEMPORARILY_REJECTED: "
                                   "Mission start denied! No valid mission; the vehicle was disarmed again")


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_px4_udp_link_serves_only_its_first_peer(emulator) -> None:
    port = _free_udp_port()  # PX4's 14540: where it sends, and where a udpin client listens
    quick = LinkParams(timeout_s=0.5, retries=1)
    with emulator(autopilot="px4", remote=("127.0.0.1", port)) as emu:
        for _ in range(2):  # a udpin client can come and go: it is always the same peer
            with VehicleLink.connect(f"udpin:127.0.0.1:{port}", timeout_s=5) as link:
                assert link.set_message_interval(1, 1.0) == 0  # it speaks (from PX4's remote port) and is answered
        # a client that sends to PX4's own port is not its first peer: PX4 keeps answering the first
        with pytest.raises(LinkTimeout):
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=2, params=quick)
    with emulator(autopilot="px4", remote=("127.0.0.1", port)) as emu:
        with VehicleLink.connect(f"udpout:{emu.address}", timeout_s=5):  # first since boot: works
            pass
        with pytest.raises(LinkTimeout):  # ...and from then on PX4 sends only to that (gone) client
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=2, params=quick)
        with pytest.raises(LinkTimeout):
            VehicleLink.connect(f"udpin:127.0.0.1:{port}", timeout_s=2, params=quick)
