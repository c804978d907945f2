"""``mavsurv emulate``: option errors, a real run listening, a run sending (--udp), Ctrl-C, the log."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.wire.dialect import mavlink

pytestmark = pytest.mark.timeout(60)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--home", "1,2"], "--home"),
        (["--home", "95,2,3"], "latitude"),
        (["--speedup", "0"], "--speedup"),
        (["--speedup", "fast"], "--speedup"),
        (["--loss", "1.5"], "--loss"),
        (["--autopilot", "inav"], "--autopilot"),
        (["--udp", "nohost"], "--udp"),
        (["--udpin", "127.0.0.1:99999"], "99999"),
        (["--udp", "127.0.0.1:1", "--udpin", "127.0.0.1:2"], "not both"),
        (["--capacity", "0"], "--capacity"),
    ],
)
def test_bad_options_exit_2_with_one_line(args, needle):
    result = CliRunner().invoke(main, ["emulate", *args])
    assert result.exit_code == 2, result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("mavsurv: error:") and needle in lines[0]


def _start(args: list[str]) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen(
        [sys.executable, "-c", "import sys; from mavsurv.cli import main; sys.exit(main())", "emulate", *args],
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ),
    )
    assert proc.stderr is not None
    first = proc.stderr.readline()
    return proc, first


def _finish(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=10)
    if proc.stderr is not None:
        proc.stderr.close()


def test_emulate_listens_answers_and_stops_on_ctrl_c(tmp_path):
    log = tmp_path / "events.jsonl"
    proc, first = _start(["--udpin", "127.0.0.1:0", "--autopilot", "ardupilot", "--speedup", "20", "--log", str(log)])
    try:
        m = re.search(r"udpout:(127\.0\.0\.1):(\d+)", first)
        assert m, first
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.settimeout(15)  # generous: a loaded CI machine may be slow to schedule the emulator
        gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        sock.sendto(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(gcs), (m[1], int(m[2])))
        parser = mavlink.MAVLink(None)
        hb = None
        for _ in range(20):
            msgs = parser.parse_buffer(sock.recv(4096)) or []
            hb = next((x for x in msgs if x.get_type() == "HEARTBEAT"), None)
            if hb is not None:
                break
        sock.close()
        assert hb is not None and hb.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=10) == 0
    finally:
        _finish(proc)
    events = [json.loads(line)["event"] for line in log.read_text().splitlines()]
    assert events[0] == "start" and "peer" in events and events[-1] == "stop"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_right_after_the_start_up_line_stops_cleanly(tmp_path, sig):
    # The start-up line says "Ctrl-C stops": from then on a signal must give the
    # "stopped" line, exit 0 and a final "stop" event, however soon it arrives.
    log = tmp_path / "events.jsonl"
    proc, first = _start(["--udpin", "127.0.0.1:0", "--log", str(log)])
    try:
        assert "Ctrl-C stops" in first, first
        proc.send_signal(sig)
        assert proc.wait(timeout=20) == 0
        assert proc.stderr is not None
        assert "mavsurv emulate: stopped after" in proc.stderr.read()
    finally:
        _finish(proc)
    events = [json.loads(line)["event"] for line in log.read_text().splitlines()]
    assert events[0] == "start" and events[-1] == "stop"


def test_emulate_udp_sends_heartbeats_to_a_listening_ground_station():
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    gcs.settimeout(5)
    port = gcs.getsockname()[1]
    proc, first = _start(["--udp", f"127.0.0.1:{port}", "--duration-s", "3"])
    try:
        assert f"127.0.0.1:{port}" in first
        data, addr = gcs.recvfrom(4096)
        msgs = mavlink.MAVLink(None).parse_buffer(data) or []
        assert any(x.get_type() == "HEARTBEAT" and x.get_srcSystem() == 1 for x in msgs)
        # Talking back reaches it too: request AUTOPILOT_VERSION.
        packer = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        gcs.sendto(mavlink.MAVLink_command_long_message(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0).pack(packer), addr)
        parser = mavlink.MAVLink(None)
        got = set()
        deadline = time.monotonic() + 3
        while time.monotonic() < deadline and not {"COMMAND_ACK", "AUTOPILOT_VERSION"} <= got:
            got |= {x.get_type() for x in parser.parse_buffer(gcs.recv(4096)) or []}
        assert {"COMMAND_ACK", "AUTOPILOT_VERSION"} <= got
        assert proc.wait(timeout=10) == 0
    finally:
        gcs.close()
        _finish(proc)


def test_port_in_use_exits_1_and_unopenable_log_exits_2(tmp_path):
    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind(("127.0.0.1", 0))
    try:
        port = taken.getsockname()[1]
        result = CliRunner().invoke(main, ["emulate", "--udpin", f"127.0.0.1:{port}", "--duration-s", "0.2"])
        assert result.exit_code == 1
        assert result.output.strip().splitlines()[-1].startswith("mavsurv: error: cannot bind")
    finally:
        taken.close()
    blocker = tmp_path / "file"
    blocker.write_text("x")
    result = CliRunner().invoke(main, ["emulate", "--udpin", "127.0.0.1:0", "--log", str(blocker / "log.jsonl")])
    assert result.exit_code == 2
    assert result.output.strip().splitlines()[-1].startswith("mavsurv: error: --log")
