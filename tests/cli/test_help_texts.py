"""Help texts (issue 17, item 8): every summary in ``mavsurv --help`` whole, no ``[x<=None]``, and each
option's help true for its command (``--timeout-s``, ``--force``)."""

from __future__ import annotations

import click
import pytest
from click.testing import CliRunner

from mavsurv.cli import main


def _help(*args: str) -> str:
    res = CliRunner().invoke(main, [*args, "--help"], terminal_width=80)
    assert res.exit_code == 0, res.output
    return res.output


def _groups():
    out = [([], main)]
    for name, cmd in main.commands.items():
        if isinstance(cmd, click.Group):
            out.append(([name], cmd))
    return out


def _commands():
    out = []
    for path, group in _groups():
        for name, cmd in group.commands.items():
            if not isinstance(cmd, click.Group):
                out.append(([*path, name], cmd))
    return out


@pytest.mark.parametrize("path", [p for p, _ in _groups()], ids=lambda p: " ".join(p) or "mavsurv")
def test_no_summary_is_cut(path):
    text = _help(*path)
    listing = text.split("Commands:", 1)[1].splitlines()
    rows = [line for line in listing if line.startswith("  ") and not line.startswith("   ")]
    assert rows, text
    for row in rows:
        assert not row.rstrip().endswith("..."), row
        assert row.rstrip().endswith("."), row  # a whole sentence, on one line


def test_every_summary_is_one_short_sentence():
    for path, group in _groups():
        for name, cmd in group.commands.items():
            whole = cmd.get_short_help_str(limit=10_000)
            assert cmd.get_short_help_str(limit=55) == whole, (path, name, whole)


def test_an_unbounded_number_shows_no_range():
    text = _help("check")
    assert "None" not in text and "x<=" not in text.split("--min-alt-m", 1)[1].split("--max-speed", 1)[0]
    assert "--min-alt-m FLOAT " in text and "--max-alt-m FLOAT " in text
    for path, _cmd in _commands():
        assert "None]" not in _help(*path), path


@pytest.mark.parametrize("command", ["download", "clear", "status", "rtl", "pause", "resume", "goto-item",
                                     "params get", "params set"])
def test_timeout_help_of_commands_that_never_arm_says_heartbeat_only(command):
    text = " ".join(_help(*command.split()).split())
    assert "Wait this long for the vehicle's first HEARTBEAT" in text
    assert "arm" not in text.split("--timeout-s", 1)[1].split("--", 1)[0].lower().replace("heartbeat", "")


def test_upload_timeout_help_names_what_it_bounds_and_sends_arming_elsewhere():
    text = " ".join(_help("upload").split())
    part = text.split("--timeout-s FLOAT RANGE", 1)[1]
    assert part.startswith(" Wait this long for the vehicle's first HEARTBEAT")
    assert "MAV_MISSION_NO_SPACE" in part and "Arming waits --ready-timeout-s" in part


def test_force_help_is_true_for_each_command():
    upload = " ".join(_help("upload").split())
    assert "--force Replace the mission even of an armed or flying vehicle" in upload
    check = " ".join(_help("check").split())
    assert "--force With --vehicle: judge an armed or flying vehicle as upload --force does" in check
    assert "changes nothing" in check
    assert "--force" not in _help("fly")  # the emulated vehicle starts disarmed: nothing to override
    clear = " ".join(_help("clear").split())
    assert "--force Clear even an armed or flying vehicle's mission" in clear


def test_fly_refuses_force_as_an_unknown_option():
    res = CliRunner().invoke(main, ["fly", "--grid", "missions/paper-6x6.yaml", "--force"])
    assert res.exit_code == 2 and "No such option '--force'" in res.stderr
