"""One address syntax for every vehicle command (issue 17, item 7).

Every command that talks to a vehicle parses its address with :mod:`mavsurv.link.address`:
``--udp H:P`` or ``--udp udpout:H:P``, ``--udpin H:P`` or ``--udpin udpin:H:P``,
``--tcp H:P`` or ``--tcp tcp:H:P``; ``check --vehicle`` takes ``H:P`` or any prefixed form.
Each form is tried on each command against a real silent peer (a bound UDP socket, a
listening TCP socket): the command must get as far as waiting for that peer's HEARTBEAT,
and name the same address.  A prefix of the other direction is refused, one line, exit 2.
"""

from __future__ import annotations

import re
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.errors import AddressError
from mavsurv.link.address import parse_address, parse_vehicle

ROOT = Path(__file__).resolve().parents[2]
PLAN = str(ROOT / "missions" / "paper-6x6" / "paper-6x6.plan")

pytestmark = pytest.mark.timeout(300)


def _invoke(*args: str):
    return CliRunner().invoke(main, list(args))


@pytest.fixture(scope="module")
def peers() -> Iterator[dict[str, int]]:
    """A silent UDP socket (a vehicle that listens and never answers), a free UDP port to listen on,
    and a TCP server that accepts and never answers."""
    udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    udp.bind(("127.0.0.1", 0))
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        free = probe.getsockname()[1]
    tcp = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    tcp.bind(("127.0.0.1", 0))
    tcp.listen(64)
    yield {"udp": udp.getsockname()[1], "udpin": free, "tcp": tcp.getsockname()[1]}
    udp.close()
    tcp.close()


#: Every command that takes --udp/--udpin/--tcp, with what else it needs to get to the link.
COMMANDS = {
    "upload": ["upload", PLAN],
    "download": ["download", "-o", "{tmp}/back.plan"],
    "clear": ["clear"],
    "rtl": ["rtl"],
    "pause": ["pause"],
    "resume": ["resume"],
    "goto-item": ["goto-item", "3"],
    "status": ["status"],
    "params get": ["params", "get", "WPNAV_SPEED"],
    "params set": ["params", "set", "WPNAV_SPEED=500"],
    "signing setup": ["signing", "setup", "--disable"],
}

#: (option, form) -> the address every form of a kind must come to.
FORMS = [("udp", "127.0.0.1:{udp}"), ("udp", "udpout:127.0.0.1:{udp}"),
         ("udpin", "127.0.0.1:{udpin}"), ("udpin", "udpin:127.0.0.1:{udpin}"),
         ("tcp", "127.0.0.1:{tcp}"), ("tcp", "tcp:127.0.0.1:{tcp}")]


def _address_commands():
    import click

    found = []

    def walk(path, cmd):
        if isinstance(cmd, click.Group):
            for name, sub in cmd.commands.items():
                walk([*path, name], sub)
        elif any("--udp" in getattr(p, "opts", ()) for p in cmd.params):
            found.append(" ".join(path))

    walk([], main)
    return found


def test_the_table_names_every_command_that_takes_an_address():
    # emulate is the vehicle side (its --udp/--udpin go through the same parser: see the banner test);
    # watch waits for no HEARTBEAT (it serves a page at once): see test_watch_takes_every_form
    assert sorted(_address_commands()) == sorted([*COMMANDS, "emulate", "watch"])


@pytest.mark.parametrize(("option", "form"), FORMS)
def test_watch_takes_every_form(peers, option, form):
    addr = form.format(**peers)
    proc = subprocess.Popen([sys.executable, "-m", "mavsurv", "watch", f"--{option}", addr, "--http", "127.0.0.1:0"],
                            cwd=ROOT, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stderr.readline()
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    port = addr.rsplit(":", 1)[1]
    assert f"mavsurv: watching {option} 127.0.0.1:{port} at http://127.0.0.1:" in line, line


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_form_reaches_the_link_of_every_command(peers, tmp_path, command):
    for kind, form in FORMS:
        text = form.format(**peers)
        args = [a.format(tmp=tmp_path) for a in COMMANDS[command]]
        res = _invoke(*args, f"--{kind}", text, "--timeout-s", "0.1", *([] if command == "signing setup" else ["-q"]))
        want = f"mavsurv: error: timeout during heartbeat at {kind} 127.0.0.1:{peers[kind]}: no vehicle HEARTBEAT"
        assert res.exit_code == 1, (command, text, res.output)
        assert res.stderr.strip().splitlines()[-1].startswith(want), (command, text, res.stderr)


@pytest.mark.parametrize(("form", "kind"), [("127.0.0.1:{udp}", "udp"), ("udpout:127.0.0.1:{udp}", "udp"),
                                            ("udpin:127.0.0.1:{udpin}", "udpin"), ("tcp:127.0.0.1:{tcp}", "tcp")])
def test_check_vehicle_takes_every_form(peers, form, kind):
    res = _invoke("check", PLAN, "--vehicle", form.format(**peers), "--timeout-s", "0.1")
    assert res.exit_code == 1, res.output
    assert res.stderr.strip().splitlines()[-1].startswith(
        f"mavsurv: error: timeout during heartbeat at {kind} 127.0.0.1:{peers[kind]}: no vehicle HEARTBEAT")


@pytest.mark.parametrize(("option", "text", "needle"), [
    ("--udp", "udpin:127.0.0.1:5", "udpin: means listen on HOST:PORT; write --udpin 127.0.0.1:5"),
    ("--udpin", "udpout:127.0.0.1:5", "udpout: means send to HOST:PORT, where the peer listens; write --udp 127.0.0.1:5"),
    ("--tcp", "udpout:127.0.0.1:5", "write --udp 127.0.0.1:5"),
    ("--udp", "tcp:127.0.0.1:5", "tcp: means connect to a TCP server; write --tcp 127.0.0.1:5"),
    ("--udp", "udp:127.0.0.1:5", "'udp:' is ambiguous"),
    ("--udp", "udpout://127.0.0.1:5", "MAVSDK's udpout:// form is not used here"),
])
def test_a_prefix_of_another_kind_is_refused_with_the_option_to_write(option, text, needle):
    for command in ("status", "upload"):
        res = _invoke(*([command, PLAN] if command == "upload" else [command]), option, text, "--timeout-s", "0.1")
        assert res.exit_code == 2, res.output
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"mavsurv: error: {option} {text!r}: "), lines
        assert needle in lines[0]


def test_check_vehicle_refuses_the_ambiguous_udp_prefix():
    res = _invoke("check", PLAN, "--vehicle", "udp:127.0.0.1:5")
    assert res.exit_code == 2
    assert "write 127.0.0.1:5 or udpout:127.0.0.1:5 to send to a vehicle that listens" in res.stderr


def test_prefixed_and_bare_forms_are_the_same_address():
    for kind, bare, prefixed in (("udp", "127.0.0.1:14540", "udpout:127.0.0.1:14540"),
                                 ("udpin", "0.0.0.0:14550", "udpin:0.0.0.0:14550"),
                                 ("tcp", "127.0.0.1:5760", "tcp:127.0.0.1:5760")):
        assert parse_address(kind, prefixed) == parse_address(kind, bare) == parse_vehicle(prefixed)
    assert parse_vehicle("127.0.0.1:14540") == parse_address("udp", "127.0.0.1:14540")
    assert parse_address("udp", "udpout:[::1]:14550").ipv6
    with pytest.raises(AddressError, match="expected HOST:PORT"):
        parse_address("udp", "udpout:14540")


def test_the_emulator_banner_form_works_on_every_vehicle_command(tmp_path):
    """`mavsurv emulate` prints how to connect; that text, pasted, works for upload, status and check."""
    proc = subprocess.Popen([sys.executable, "-m", "mavsurv", "emulate", "--udpin", "udpin:127.0.0.1:0", "--speedup", "20"],
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        banner = proc.stderr.readline()
        m = re.search(r"\(connect with --udp (\S+), pymavlink (udpout:\S+)\)", banner)
        assert m, banner
        bare, prefixed = m.group(1), m.group(2)
        for form in (bare, prefixed):
            res = _invoke("status", "--udp", form, "-q", "--target-sysid", "1")
            assert res.exit_code == 0 and f"udp {bare}:" in res.stdout, res.output
            res = _invoke("upload", PLAN, "--udp", form, "-q", "--target-sysid", "1")
            assert res.exit_code == 0 and "verified" in res.stdout, res.output
            res = _invoke("check", PLAN, "--vehicle", form)
            assert res.exit_code == 0 and "0 errors: ready to upload" in res.stdout, res.output
    finally:
        proc.terminate()
        proc.wait(timeout=30)
