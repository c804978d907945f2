"""Waiting for the first HEARTBEAT (issue 17, item 7): a line says so at once, the timeout names the
address and what to check, and a port where nothing listens fails early with the default timeout."""

from __future__ import annotations

import socket

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.link.discovery import REFUSED_GIVE_UP_S

pytestmark = pytest.mark.timeout(120)


def _invoke(*args: str):
    return CliRunner().invoke(main, list(args))


def _closed_udp_port() -> int:
    """A loopback port nothing listens on (the kernel answers 'port unreachable')."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def test_a_port_where_nothing_listens_fails_early_with_the_default_timeout():
    port = _closed_udp_port()
    res = _invoke("status", "--udp", f"127.0.0.1:{port}")  # default --timeout-s 15
    assert res.exit_code == 1
    lines = res.stderr.strip().splitlines()
    assert lines[0] == f"mavsurv: waiting for a heartbeat from udp 127.0.0.1:{port} (up to 15 s)…"
    assert lines[-1] == (f"mavsurv: error: timeout during heartbeat at udp 127.0.0.1:{port}: nothing listens "
                         f"there (our datagrams came back 'port unreachable' for {REFUSED_GIVE_UP_S:.0f} s); "
                         f"check the address and port: does a vehicle listen at 127.0.0.1:{port}? "
                         "(mavsurv emulate prints its port)")
    assert len(lines) == 2


def test_an_explicit_timeout_is_waited_in_full_even_when_refused():
    port = _closed_udp_port()
    res = _invoke("status", "--udp", f"127.0.0.1:{port}", "--timeout-s", "1", "-q")
    assert res.exit_code == 1
    assert res.stderr.strip() == (f"mavsurv: error: timeout during heartbeat at udp 127.0.0.1:{port}: no vehicle "
                                  f"HEARTBEAT in 1 s; check the address and port: does a vehicle listen at "
                                  f"127.0.0.1:{port}? (mavsurv emulate prints its port)")


def test_check_vehicle_says_it_waits_and_hints_on_timeout(make_mission, tmp_path):
    from mavsurv.mission import formats

    plan = tmp_path / "m.plan"
    formats.write(str(plan), make_mission())
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as silent:
        silent.bind(("127.0.0.1", 0))
        port = silent.getsockname()[1]
        res = _invoke("check", str(plan), "--vehicle", f"127.0.0.1:{port}", "--timeout-s", "1")
    assert res.exit_code == 1
    lines = res.stderr.strip().splitlines()
    assert lines[0] == f"mavsurv: waiting for a heartbeat from udp 127.0.0.1:{port} (up to 1 s)…"
    assert lines[-1].endswith(f"no vehicle HEARTBEAT in 1 s; check the address and port: does a vehicle listen "
                              f"at 127.0.0.1:{port}? (mavsurv emulate prints its port)")


def test_listening_hint_names_the_direction():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    res = _invoke("status", "--udpin", f"127.0.0.1:{port}", "--timeout-s", "0.5", "-q")
    assert res.exit_code == 1
    assert res.stderr.strip().endswith(f"check the port: does the vehicle send to 127.0.0.1:{port}? "
                                       "(or use --udp if it listens)")


def test_the_refusal_watch_is_off_once_connected(emulator):
    """IP_RECVERR queues every ICMP error: it is on only while waiting, so a long link never fills up."""
    from mavsurv.link.records import LinkParams
    from mavsurv.link.vehicle_link import VehicleLink

    with emulator() as emu, VehicleLink.connect(f"udpout:{emu.address}", params=LinkParams(),
                                                refused_give_up_s=REFUSED_GIVE_UP_S) as link:
        recverr = getattr(socket, "IP_RECVERR", 11)
        assert link._conn.port.getsockopt(socket.IPPROTO_IP, recverr) == 0
        assert link.refused_for_s(0.0) is None
