"""The links field crews use: a serial line (pseudo-terminal pair), several vehicles on one link, IPv6,
and the waiting message.  Real emulators, the real CLI."""

from __future__ import annotations

import contextlib
import os
import socket

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.emulator.serial_bridge import SerialBridge
from mavsurv.errors import AddressError, InputError
from mavsurv.link import LinkParams, VehicleLink
from mavsurv.link.address import Address, parse_address
from mavsurv.link.verify import mission_differences
from mavsurv.mission import formats


def _invoke(*args: str):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def _free_udp_port(host: str = "127.0.0.1") -> int:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_DGRAM) as probe:
        probe.bind((host, 0))
        return int(probe.getsockname()[1])


@pytest.fixture
def pty_pair():
    """(master fd, slave path) of a pseudo-terminal pair; the slave fd stays open while the test runs."""
    master, slave = os.openpty()
    try:
        yield master, os.ttyname(slave)
    finally:
        os.close(slave)
        os.close(master)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_upload_verify_and_status_over_a_serial_line(emulator, make_mission, pty_pair, tmp_path, autopilot) -> None:
    master, path = pty_pair
    mission = make_mission(autopilot)
    plan = tmp_path / "small.plan"
    formats.write(plan, mission)
    with emulator(autopilot=autopilot) as emu, SerialBridge(master, ("127.0.0.1", emu.port)) as bridge:
        res = _invoke("upload", str(plan), "--serial", f"{path}:57600", "--fence", "-q")
        assert res.exit_code == 0, res.stderr
        assert res.stdout.startswith("uploaded ") and f"at serial {path} at 57600 baud" in res.stdout
        assert mission_differences(mission.items, emu.mission(0), home_slot=autopilot == "ardupilot",
                                   ardupilot=autopilot == "ardupilot") == []
        assert len(emu.mission(1)) == 4
        res = _invoke("status", "--serial", path, "-q")
        assert res.exit_code == 0, res.stderr
        assert "GPS 3D fix, 12 satellites" in res.stdout
        assert bridge.bytes_in > 0 and bridge.bytes_out > 0  # it really went down the line


def test_serial_address_forms(tmp_path) -> None:
    assert parse_address("serial", "/dev/ttyUSB0") == Address(kind="serial", host="/dev/ttyUSB0", port=57600)
    assert parse_address("serial", "COM3:115200").port == 115200
    with pytest.raises(AddressError, match="12345 baud is not a standard rate"):
        parse_address("serial", "/dev/ttyUSB0:12345")
    res = _invoke("status", "--serial", str(tmp_path / "no-such-tty"))
    assert res.exit_code == 2 and "no such device" in res.stderr


def test_two_vehicles_on_one_link_are_refused_without_a_choice(emulator, make_mission) -> None:
    port = _free_udp_port()
    with emulator(autopilot="px4", sysid=1, remote=("127.0.0.1", port)), \
            emulator(autopilot="ardupilot", sysid=7, remote=("127.0.0.1", port)) as ap:
        res = _invoke("status", "--udpin", f"127.0.0.1:{port}", "-q")
        assert res.exit_code == 2
        assert res.stderr.strip() == (
            f"mavsurv: error: 2 vehicles heard at udpin 127.0.0.1:{port}: sysid 1 compid 1 (px4), "
            "sysid 7 compid 1 (ardupilot); choose one with --target-sysid (and --target-compid)")
        mission = make_mission("ardupilot")
        with VehicleLink.connect(f"udpin:127.0.0.1:{port}", target_sysid=7, params=LinkParams()) as link:
            assert (link.target_system, link.autopilot) == (7, "ardupilot")
            assert link.upload(mission).verified  # the other vehicle ignores what is meant for sysid 7
        assert len(ap.mission()) == len(mission.items)
        res = _invoke("status", "--udpin", f"127.0.0.1:{port}", "--target-sysid", "1", "-q")
        assert res.exit_code == 0 and "(px4)" in res.stdout
        res = _invoke("status", "--udpin", f"127.0.0.1:{port}", "--target-sysid", "9", "--timeout-s", "2.5", "-q")
        assert res.exit_code == 1 and "no vehicle HEARTBEAT from sysid 9" in res.stderr
        assert "heard only sysid 1 compid 1 (px4), sysid 7 compid 1 (ardupilot)" in res.stderr


def test_library_without_discovery_takes_the_first_vehicle_and_refuses_with_it(emulator) -> None:
    port = _free_udp_port()
    with emulator(autopilot="px4", sysid=3, remote=("127.0.0.1", port)), \
            emulator(autopilot="px4", sysid=4, remote=("127.0.0.1", port)):
        with VehicleLink.connect(f"udpin:127.0.0.1:{port}") as link:
            assert link.target_system in (3, 4)
        with pytest.raises(InputError, match="2 vehicles heard"):
            VehicleLink.connect(f"udpin:127.0.0.1:{port}", discover_s=1.5)


def test_ipv6_udp_link(emulator, make_mission, tmp_path) -> None:
    if not socket.has_ipv6:
        pytest.skip("no IPv6 on this machine")
    try:
        _free_udp_port("::1")
    except OSError:
        pytest.skip("no IPv6 loopback (::1) on this machine")
    mission = make_mission("px4")
    plan = tmp_path / "small.plan"
    formats.write(plan, mission)
    with emulator(autopilot="px4", host="::1") as emu:
        assert emu.address == f"[::1]:{emu.port}"
        res = _invoke("upload", str(plan), "--udp", emu.address, "-q")
        assert res.exit_code == 0, res.stderr
        assert f"at udp [::1]:{emu.port}" in res.stdout
        assert len(emu.mission()) == len(mission.items)
    with pytest.raises(AddressError, match="in brackets"):
        parse_address("udp", "::1:14550")
    with pytest.raises(AddressError, match="IPv6 is offered for UDP only"):
        parse_address("tcp", "[::1]:5760")
    with pytest.raises(AddressError, match="not a valid IPv6 address"):
        parse_address("udp", "[::g]:14550")


def test_waiting_message_while_no_vehicle_answers() -> None:
    port = _free_udp_port()
    res = _invoke("status", "--udp", f"127.0.0.1:{port}", "--timeout-s", "1.5")
    assert res.exit_code == 1
    lines = res.stderr.splitlines()
    assert lines[0] == f"mavsurv: waiting for a heartbeat from udp 127.0.0.1:{port} (up to 1.5 s)…"
    assert lines[-1].startswith("mavsurv: error: timeout during heartbeat")


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
@pytest.mark.parametrize("camera", ["none", "roi", "photo", "video"])
def test_plan_upload_verify_start_and_fly_every_camera(emulator, autopilot, camera, tmp_path) -> None:
    """The whole path from the CLI on a vehicle that refuses to arm for its first second."""
    import json
    from pathlib import Path

    paper = Path(__file__).resolve().parents[2] / "missions" / "paper-6x6.yaml"
    log = tmp_path / "emu.jsonl"
    from mavsurv.survey.survey_map import SurveyMap

    smap = SurveyMap.from_yaml(paper)
    lat, lon = smap.grid.cell_to_latlon(smap.start)
    with emulator(autopilot=autopilot, speedup=60, prearm_s=1.0, home=(lat, lon, smap.grid.alt_m),
                  log_path=log) as emu:
        res = _invoke("upload", "--grid", str(paper), "--method", "exact", "--camera", camera,
                      "--udp", emu.address, "--start", "--timeout-s", "20", "-q")
        assert res.exit_code == 0, res.stderr
        assert "verified" in res.stdout and "armed and started" in res.stdout
        s = emu.wait_until(lambda s: s.mission_finished and s.landed and not s.armed, timeout_s=60)
        stored = [it.command for it in emu.mission()]
    assert s.photos == (3 if camera == "photo" else 0)
    rois = stored.count(195)
    assert rois == (0 if camera == "none" else 3) and stored.count(197) == rois
    assert (2500 in stored, 2501 in stored) == ((camera == "video",) * 2)
    events = [json.loads(line)["event"] for line in log.read_text().splitlines()]
    assert events.count("capture") == s.photos


def test_emulate_serves_a_serial_line_for_the_cli(tmp_path) -> None:
    """``mavsurv emulate --serial`` on one pty, ``mavsurv status --serial`` on another, bytes relayed
    between their master ends as socat would."""
    import select
    import subprocess
    import sys
    import threading

    m1, s1 = os.openpty()
    m2, s2 = os.openpty()
    stop = threading.Event()

    def relay() -> None:
        while not stop.is_set():
            ready, _, _ = select.select([m1, m2], [], [], 0.05)
            for src, dst in ((m1, m2), (m2, m1)):
                if src in ready:
                    with contextlib.suppress(OSError):
                        os.write(dst, os.read(src, 4096))

    t = threading.Thread(target=relay, daemon=True)
    t.start()
    proc = subprocess.Popen([sys.executable, "-m", "mavsurv", "emulate", "--autopilot", "ardupilot", "--sysid", "42",
                             "--udpin", "127.0.0.1:0", "--serial", os.ttyname(s1), "--duration-s", "60"],
                            stderr=subprocess.PIPE, text=True)
    try:
        first = proc.stderr.readline()
        assert f"ardupilot vehicle sysid 42 on serial {os.ttyname(s1)}" in first, first
        res = _invoke("status", "--serial", os.ttyname(s2), "--target-sysid", "42", "-q")
        assert res.exit_code == 0, res.stderr
        assert "mode STABILIZE, disarmed (ardupilot)" in res.stdout
    finally:
        proc.terminate()
        proc.wait(timeout=10)
        stop.set()
        t.join(timeout=2)
        for fd in (m1, s1, m2, s2):
            os.close(fd)
