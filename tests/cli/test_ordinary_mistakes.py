"""Ordinary mistakes (issue 17, item 7): each is one line ``mavsurv: error: ...`` and exit 2, no traceback,
nothing half-written, and checked before any long work starts."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.errors import InputError
from mavsurv.wire import signing

ROOT = Path(__file__).resolve().parents[2]
MAP = str(ROOT / "missions" / "paper-6x6.yaml")


def _invoke(*args: str):
    return CliRunner().invoke(main, list(args))


def _one_line(res, code: int = 2) -> str:
    assert isinstance(res.exception, SystemExit), repr(res.exception)
    assert res.exit_code == code, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("mavsurv: error: "), lines
    assert "Traceback" not in res.output
    return lines[0]


# -- signing keygen ------------------------------------------------------------------------------
# Tests run as root, for whom a chmod'ed folder is still writable: the places below fail for root too.
@pytest.mark.parametrize(("where", "want"), [
    ("{afile}/key", "KEY_FILE {afile}/key: {afile} is not a directory"),
    ("{tmp}/missing/key", "KEY_FILE {tmp}/missing/key: directory {tmp}/missing does not exist"),
    ("/proc/self/key", "KEY_FILE /proc/self/key: cannot write in /proc/self"),
])
def test_keygen_into_a_place_that_cannot_hold_a_file_is_one_line(tmp_path, where, want):
    afile = tmp_path / "file.txt"
    afile.write_text("not a folder")
    path = where.format(tmp=tmp_path, afile=afile)
    line = _one_line(_invoke("signing", "keygen", path))
    assert want.format(tmp=tmp_path, afile=afile) in line
    assert not os.path.lexists(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt"]  # no probe or key left behind


def test_keygen_writes_a_0600_key_once_and_never_overwrites(tmp_path):
    key = tmp_path / "v.key"
    res = _invoke("signing", "keygen", str(key))
    assert res.exit_code == 0, res.output
    first = key.read_bytes()
    assert len(first) == 32 and (key.stat().st_mode & 0o777) == 0o600
    assert "exists; not overwriting a key" in _one_line(_invoke("signing", "keygen", str(key)))
    assert key.read_bytes() == first


def test_write_key_file_refuses_an_existing_file_and_a_missing_folder(tmp_path):
    key = tmp_path / "k"
    key.write_bytes(b"keep me")
    with pytest.raises(InputError, match="exists; not overwriting"):
        signing.write_key_file(key, bytes(32))
    assert key.read_bytes() == b"keep me"
    with pytest.raises(InputError, match=r"cannot create the key file \(No such file or directory\)"):
        signing.write_key_file(tmp_path / "no" / "k", bytes(32))


# -- --seed: a non-negative integer on every command that takes one -----------------------------
def _seeded_commands():
    """(path, command) of every command with a --seed option, found by walking the CLI."""
    import click

    out = []

    def walk(path, cmd):
        if isinstance(cmd, click.Group):
            for name, sub in cmd.commands.items():
                walk([*path, name], sub)
        elif any("--seed" in getattr(p, "opts", ()) for p in cmd.params):
            out.append(path)

    walk([], main)
    return out


#: What each command needs besides --seed to get as far as parsing it.
_SEED_ARGS = {"plan": ["--grid", MAP], "reproduce": ["--grid", MAP], "check": ["--grid", MAP],
              "upload": ["--grid", MAP, "--udp", "127.0.0.1:9"], "fly": ["--grid", MAP], "emulate": [],
              "tune": [MAP], "sweep": [MAP]}


def test_every_seed_option_refuses_a_negative_seed():
    found = _seeded_commands()
    assert {"plan", "check", "upload", "fly", "emulate"} <= {p[0] for p in found}
    for path in found:
        line = _one_line(_invoke(*path, *_SEED_ARGS[path[0]], "--seed", "-5"))
        assert "'--seed': -5 is not in the range x>=0" in line, (path, line)


# -- emulate: never beyond loopback unless meant ------------------------------------------------
@pytest.mark.parametrize(("args", "why"), [
    (["--udpin", "127.0.0.1:0", "--bind", "0.0.0.0"], "--bind 0.0.0.0 would bind 0.0.0.0, beyond loopback"),
    (["--udpin", "0.0.0.0:0"], "--udpin 0.0.0.0:0 would bind 0.0.0.0, beyond loopback"),
    (["--udp", "192.0.2.7:14550"], "--udp 192.0.2.7:14550 would bind 0.0.0.0, beyond loopback"),
])
def test_emulate_refuses_to_bind_beyond_loopback_without_allow_remote(args, why):
    line = _one_line(_invoke("emulate", *args, "--duration-s", "0.2"))
    assert why in line and "--allow-remote" in line


def test_emulate_binds_beyond_loopback_with_allow_remote_and_warns():
    res = _invoke("emulate", "--udpin", "127.0.0.1:0", "--bind", "0.0.0.0", "--allow-remote", "--duration-s", "0.2")
    assert res.exit_code == 0, res.output
    assert "listening on 0.0.0.0:" in res.stderr and "warning: listening on 0.0.0.0, beyond loopback" in res.stderr
    # the banner's address is one a client on this machine can use
    assert "(connect with --udp 127.0.0.1:" in res.stderr


# -- plan: contradictory or impossible builder options, refused before planning ------------------
def test_no_fence_with_a_fence_margin_is_refused(tmp_path):
    out = tmp_path / "out"
    for extra in ([], ["--out", str(out)]):
        line = _one_line(_invoke("plan", "--grid", MAP, "-q", "--no-fence", "--fence-margin-m", "5", *extra))
        assert line == "mavsurv: error: --fence-margin-m sets the geofence that --no-fence leaves out; give one of them"
    assert not out.exists()
    # each alone is fine
    assert _invoke("plan", "--grid", MAP, "-q", "--no-fence", "--method", "exact").exit_code == 0


@pytest.mark.parametrize("extra", [[], ["--out", "{out}"]])
def test_loop_minus_one_is_one_line_with_and_without_out(tmp_path, extra):
    out = tmp_path / "out"
    args = [a.format(out=out) for a in extra]
    line = _one_line(_invoke("plan", "--grid", MAP, "-q", "--loop", "-1", *args))
    assert line == ("mavsurv: error: Invalid value for '--loop': -1 is negative: give a repeat count N >= 0, "
                    "or 'forever' for an endless patrol (ArduPilot only)")
    # forever on PX4 numbering: the same answer with or without --out, and before any planning
    line = _one_line(_invoke("plan", "--grid", MAP, "-q", "--loop", "forever", *args))
    assert "--loop forever cannot be expressed for PX4" in line
    assert not out.exists()


def test_loop_forever_for_ardupilot_still_plans(tmp_path):
    res = _invoke("plan", "--grid", MAP, "-q", "--method", "exact", "--loop", "forever", "--autopilot", "ardupilot",
                  "--out", str(tmp_path / "o"))
    assert res.exit_code == 0, res.output
    assert (tmp_path / "o" / "paper-6x6.waypoints").exists()


@pytest.mark.parametrize("dest", ["127.0.0.1:14551", "localhost:14551", "[::1]:14551"])
def test_emulate_sending_to_this_machine_needs_no_allow_remote(dest):
    res = _invoke("emulate", "--udp", dest, "--duration-s", "0.2")
    assert res.exit_code == 0, res.output
    assert f"sending to {dest} (clients listen there: --udpin {dest}, pymavlink udpin:{dest})" in res.stderr
    assert "warning" not in res.stderr


@pytest.mark.parametrize("command", [["fly", "--grid", MAP], ["check", "--grid", MAP],
                                     ["upload", "--grid", MAP, "--udp", "127.0.0.1:9"]])
def test_no_fence_with_a_fence_margin_is_refused_by_every_builder_command(command):
    line = _one_line(_invoke(*command, "--no-fence", "--fence-margin-m", "5"))
    assert line == "mavsurv: error: --fence-margin-m sets the geofence that --no-fence leaves out; give one of them"
