"""Bad options: one line, exit 2, refused before learning, flying or downloading starts."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.cli.common import plural
from mavsurv.cli.files import FORMAT_SUFFIX
from mavsurv.mission import formats

ROOT = Path(__file__).resolve().parents[2]
MAP = str(ROOT / "missions" / "paper-6x6.yaml")
PLAN = str(ROOT / "missions" / "paper-6x6" / "paper-6x6.plan")
NOBODY = "127.0.0.1:9"  # discard port: nothing answers, so a command that got this far would time out


def _invoke(*args: str):
    return CliRunner().invoke(main, list(args))


def _one_line(res, code: int = 2) -> str:
    assert isinstance(res.exception, SystemExit), res.exception
    assert res.exit_code == code, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("mavsurv: error: "), lines
    return lines[0]


@pytest.mark.parametrize(("args", "want"), [
    (["plan", "--grid", MAP, "--out", "/proc/x"], "--out /proc/x: cannot create it in /proc"),
    (["plan", "--grid", MAP, "--out", "{afile}/sub"], "afile is not a directory"),
    (["plan", "--grid", MAP, "--out", "{afile}"], "exists and is not a directory"),
    (["reproduce", "--grid", MAP, "--out", "/proc/rr"], "--out /proc/rr: cannot create it in /proc"),
    (["fly", "--grid", MAP, "--out", "/proc/ff"], "--out /proc/ff: cannot create it in /proc"),
    (["export", PLAN, "--format", "plan", "-o", "/proc/x.plan"], "-o/--output /proc/x.plan: cannot write in /proc"),
    (["export", PLAN, "--format", "wpl", "-o", "{tmp}/nodir/x.waypoints"], "nodir does not exist"),
    (["export", PLAN, "--format", "wpl", "-o", "{tmp}/x.txt"], "suffix '.txt', expected .waypoints"),
    (["export", PLAN, "--format", "plan", "-o", "{tmp}"], "is a directory"),
    (["show", PLAN, "--png", "/proc/x.png"], "--png /proc/x.png: cannot write in /proc"),
    (["show", PLAN, "--png", "{tmp}/x.jpg"], "--png {tmp}/x.jpg: suffix '.jpg', expected .png"),
    (["download", "--udp", NOBODY, "-o", "/proc/x.plan"], "-o/--output /proc/x.plan: cannot write in /proc"),
    (["download", "--udp", NOBODY, "-o", "{tmp}/x.txt"], "suffix '.txt', expected .plan or .waypoints"),
    (["download", "--udp", NOBODY, "--fence", "-o", "{tmp}/x.waypoints"], "cannot hold a fence"),
    (["emulate", "--log", "/proc/x.log"], "--log /proc/x.log: cannot write in /proc"),
    (["emulate", "--log", "{tmp}"], "is a directory"),
])
def test_bad_output_paths_are_refused_before_the_work(tmp_path, args, want):
    afile = tmp_path / "afile"
    afile.write_text("x")
    args = [a.format(tmp=tmp_path, afile=afile) for a in args]
    res = _invoke(*args, *(["--timeout-s", "0.1"] if args[0] == "download" else []))
    line = _one_line(res)
    assert want.format(tmp=tmp_path) in line, line
    assert "learning" not in res.stderr and "timeout" not in line  # nothing was started
    assert list(tmp_path.iterdir()) == [afile]


@pytest.mark.parametrize("args", [
    ["plan", "--grid", MAP], ["reproduce", "--grid", MAP], ["fly", "--grid", MAP],
    ["upload", "--grid", MAP, "--udp", NOBODY], ["emulate"],
])
def test_a_negative_seed_is_a_usage_error_everywhere(args):
    line = _one_line(_invoke(*args, "--seed", "-5"))
    assert "'--seed': -5 is not in the range x>=0" in line


def test_a_px4_waypoints_file_round_trips_as_px4_when_asked_and_is_not_guessed(tmp_path):
    wpl = tmp_path / "m.waypoints"
    assert _invoke("export", PLAN, "--format", "wpl", "-o", str(wpl)).exit_code == 0
    line = _one_line(_invoke("export", str(wpl), "--format", "plan", "-o", str(tmp_path / "b.plan")))
    assert "does not record its autopilot" in line and "--autopilot px4" in line
    assert not (tmp_path / "b.plan").exists()
    back = tmp_path / "b.plan"
    assert _invoke("export", str(wpl), "--format", "plan", "--autopilot", "px4", "-o", str(back)).exit_code == 0
    doc = json.loads(back.read_text())
    assert doc["mission"]["firmwareType"] == 12 == json.loads(Path(PLAN).read_text())["mission"]["firmwareType"]
    assert formats.read(back).items == formats.read(PLAN).items
    assert "fly" in _one_line(_invoke("fly", str(wpl)))
    shown = _invoke("show", str(wpl))
    assert shown.exit_code == 0 and "autopilot not recorded" in shown.stdout.splitlines()[0]


def test_bare_mavsurv_prints_the_help_and_python_m_mavsurv_works():
    for argv in ([sys.executable, "-m", "mavsurv"], [sys.executable, "-m", "mavsurv.cli"]):
        proc = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.startswith("Usage: mavsurv") and "plan" in proc.stdout and proc.stderr == ""
    proc = subprocess.run([sys.executable, "-m", "mavsurv", "show", PLAN], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.startswith(f"{PLAN}: px4, ")


def test_messages_use_singular_and_plural():
    assert (plural(1, "action"), plural(2, "action"), plural(0, "mission item")) == \
        ("1 action", "2 actions", "0 mission items")
    res = _invoke("show", PLAN)
    head = res.stdout.splitlines()[0]
    assert "0 rally points" in head and "1 " not in head.replace("mission items", "")


def test_export_suffixes_match_the_formats():
    assert FORMAT_SUFFIX == formats.FORMATS


def test_formats_write_refuses_the_txt_suffix(tmp_path):
    from mavsurv.errors import InputError

    with pytest.raises(InputError, match=r"unknown mission file suffix '\.txt'"):
        formats.write(tmp_path / "x.txt", formats.read(PLAN))
