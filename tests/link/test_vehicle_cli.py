"""`mavsurv upload / download / clear / fly` through the real CLI (CliRunner) against the emulator."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.link.verify import mission_differences
from mavsurv.mission import formats

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "missions" / "paper-6x6.yaml"


def _invoke(*args: str):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_upload_file_download_clear(emulator, make_mission, tmp_path) -> None:
    mission = make_mission("px4")
    plan_path = tmp_path / "small.plan"
    formats.write(plan_path, mission)
    with emulator(autopilot="px4") as emu:
        res = _invoke("upload", str(plan_path), "--udp", emu.address, "--fence", "-q")
        assert res.exit_code == 0, res.stderr
        lines = res.stdout.strip().splitlines()
        assert len(lines) == 1 and "verified" in lines[0] and f"udp {emu.address}" in lines[0]
        assert mission_differences(mission.items, emu.mission(0), home_slot=False, ardupilot=False) == []
        assert len(emu.mission(1)) == 4

        out = tmp_path / "back.waypoints"
        res = _invoke("download", "--udp", emu.address, "-o", str(out), "-q")
        assert res.exit_code == 0, res.stderr
        assert f"downloaded {len(mission.items)} mission items" in res.stdout
        back = formats.read(out)
        assert [it.command for it in back.items][-len(mission.items):] == [it.command for it in mission.items]

        res = _invoke("clear", "--udp", emu.address)
        assert res.exit_code == 0 and res.stdout.startswith("cleared")
        assert emu.mission(0) == ()


def test_upload_grid_auto_detects_ardupilot_and_starts(emulator) -> None:
    with emulator(autopilot="ardupilot", speedup=20) as emu:
        res = _invoke("upload", "--grid", str(PAPER), "--udp", emu.address, "--method", "exact",
                      "--fence", "--start", "--loop", "1")
        assert res.exit_code == 0, res.stderr
        assert "to ardupilot at" in res.stdout and "armed and started" in res.stdout
        stored = emu.mission(0)
        # home slot + takeoff first, a DO_JUMP for the loop, land last
        assert stored[1].command == 22 and stored[-1].command == 21
        assert any(it.command == 177 for it in stored)
        assert len(emu.mission(1)) > 0
        assert emu.snapshot().armed
        assert "uploading" in res.stderr  # the progress bar goes to stderr


def test_upload_with_mavsdk_backend(emulator, make_mission, tmp_path) -> None:
    path = tmp_path / "m.plan"
    formats.write(path, make_mission("px4"))
    with emulator(autopilot="px4") as emu:
        res = _invoke("upload", str(path), "--udp", emu.address, "--backend", "mavsdk", "-q")
        assert res.exit_code == 0, res.stderr
        assert "verified" in res.stdout
        assert len(emu.mission(0)) == 8


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--udp", "localhost"], "--udp 'localhost': expected HOST:PORT"),
        (["--udp", "127.0.0.1:99999"], "outside 1..65535"),
        (["--tcp", "no host:5760"], "not a valid host"),
        ([], "no vehicle address"),
        (["--udp", "127.0.0.1:5", "--tcp", "127.0.0.1:6"], "only one"),
    ],
)
def test_bad_addresses_are_usage_errors(tmp_path, make_mission, args: list[str], needle: str) -> None:
    path = tmp_path / "m.plan"
    formats.write(path, make_mission("px4"))
    res = _invoke("upload", str(path), *args)
    assert res.exit_code == 2
    assert res.stderr.count("\n") == 1 and needle in res.stderr and res.stdout == ""


def test_mission_source_must_be_exactly_one(tmp_path) -> None:
    res = _invoke("upload", "--udp", "127.0.0.1:5")
    assert res.exit_code == 2 and "MISSION_FILE or --grid" in res.stderr


def test_no_heartbeat_is_one_line_naming_the_address(make_mission, tmp_path) -> None:
    path = tmp_path / "m.plan"
    formats.write(path, make_mission("px4"))
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as silent:
        silent.bind(("127.0.0.1", 0))
        port = silent.getsockname()[1]
        # a subprocess: the real entry point, its exit code and its stderr
        cmd = [sys.executable, "-c", "from mavsurv.cli import main; main()",
               "upload", str(path), "--udp", f"127.0.0.1:{port}", "--timeout-s", "1", "-q"]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    assert proc.stderr.strip() == (f"mavsurv: error: timeout during heartbeat at udp 127.0.0.1:{port}"
                                   f": no vehicle HEARTBEAT in 1 s; check the address and port: does a vehicle "
                                   f"listen at 127.0.0.1:{port}? (mavsurv emulate prints its port)")
    assert proc.stdout == ""


def test_nack_is_one_line_with_the_result_name(emulator, make_mission, tmp_path) -> None:
    path = tmp_path / "m.plan"
    formats.write(path, make_mission("px4", n_waypoints=10))
    with emulator(autopilot="px4", capacity=3) as emu:
        res = _invoke("upload", str(path), "--udp", emu.address, "--timeout-s", "0.5", "-q")
    assert res.exit_code == 1
    assert res.stderr == "mavsurv: error: vehicle rejected mission upload with MAV_MISSION_NO_SPACE\n"
    assert res.stdout == ""


def test_fly_grid_json(tmp_path) -> None:
    out = tmp_path / "out"
    res = _invoke("fly", "--grid", str(PAPER), "--method", "exact", "--speedup", "50", "--json",
                  "--camera", "photo", "--out", str(out))
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert set(doc) == {"flight_time_s", "distance_m", "items_reached", "targets", "photos_elsewhere"}
    assert set(doc["targets"]) == {"gate", "yard", "tower"}
    assert [doc["targets"][n]["photos"] for n in ("gate", "yard", "tower")] == [1, 1, 1]
    assert doc["photos_elsewhere"] == 0
    firsts = [doc["targets"][n]["first_visit_s"] for n in ("gate", "yard", "tower")]
    assert all(f is not None for f in firsts) and firsts == sorted(firsts)
    assert sorted(p.name for p in out.iterdir()) == ["paper-6x6-flight.png", "paper-6x6-track.geojson"]


def test_fly_mission_file_reports_holding_waypoints(make_mission, tmp_path) -> None:
    path = tmp_path / "hold.plan"
    formats.write(path, make_mission("px4", n_waypoints=3, hold_s=1.0))
    res = _invoke("fly", str(path), "--speedup", "50", "--autopilot", "ardupilot")
    assert res.exit_code == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[0].startswith("flight time ")
    # ArduPilot numbering: home at 0, takeoff at 1, the three waypoints at 2..4
    assert [ln.split(":")[0].strip() for ln in lines[1:]] == ["wp2", "wp3", "wp4"]
    assert all("1 visit" in ln for ln in lines[1:])


def test_no_verify_reports_acknowledged_and_download_plan_of_ardupilot(emulator, make_mission, tmp_path) -> None:
    path = tmp_path / "m.waypoints"
    mission = make_mission("ardupilot")
    formats.write(path, mission)
    with emulator(autopilot="ardupilot") as emu:
        res = _invoke("upload", str(path), "--udp", emu.address, "--no-verify", "-q")
        assert res.exit_code == 0, res.stderr
        assert "acknowledged, not verified" in res.stdout and "to ardupilot" in res.stdout
        out = tmp_path / "back.plan"
        res = _invoke("download", "--udp", emu.address, "-o", str(out), "--fence", "-q")
        assert res.exit_code == 0, res.stderr
        assert "+ 0 fence + 0 rally" in res.stdout
    back = formats.read(out)
    assert back.autopilot == "ardupilot"
    assert [it.command for it in back.items[1:]] == [it.command for it in mission.items[1:]]
    assert (back.home_lat_deg, back.home_lon_deg) == pytest.approx((mission.home_lat_deg, mission.home_lon_deg))


@pytest.mark.parametrize(
    ("command", "flags", "named"),
    [
        ("upload", ["--loop", "2"], "--loop only applies"),
        ("upload", ["--loop", "2", "--hold-s", "3", "--method", "improved", "--seed", "0"],
         "--loop, --hold-s, --method, --seed only apply"),
        ("fly", ["--method", "exact"], "--method only applies"),
        ("fly", ["--seed", "4", "--hold-s", "0"], "--hold-s, --seed only apply"),
    ],
)
def test_grid_only_flags_with_a_mission_file_are_refused(emulator, make_mission, tmp_path, command: str,
                                                         flags: list[str], named: str) -> None:
    # a defaulted value given explicitly is refused too: it would be ignored just the same
    path = tmp_path / "m.plan"
    formats.write(path, make_mission("px4"))
    with emulator(autopilot="px4") as emu:
        address = ["--udp", emu.address] if command == "upload" else []
        res = _invoke(command, str(path), *address, *flags, "-q")
        assert res.exit_code == 2 and res.stdout == ""
        assert res.stderr.count("\n") == 1
        assert f"{named} to --grid, not to a MISSION_FILE ({path})" in res.stderr
        assert emu.mission(0) == ()  # nothing was uploaded


def test_upload_grid_flags_still_apply_with_grid(emulator) -> None:
    with emulator(autopilot="px4") as emu:
        res = _invoke("upload", "--grid", str(PAPER), "--udp", emu.address, "--loop", "2", "--seed", "1", "-q")
        assert res.exit_code == 0, res.stderr
        jumps = [it for it in emu.mission(0) if it.command == 177]
        assert len(jumps) == 1 and jumps[0].param2 == 2.0


def test_upload_grid_builds_for_the_detected_autopilot(emulator) -> None:
    # 'forever' exists only on ArduPilot: the mission is built once the vehicle's flavour is known.
    with emulator(autopilot="ardupilot") as emu:
        res = _invoke("upload", "--grid", str(PAPER), "--udp", emu.address, "--method", "exact",
                      "--loop", "forever", "--speed-m-s", "7.5", "-q")
        assert res.exit_code == 0, res.stderr
        stored = emu.mission(0)
        jumps = [it for it in stored if it.command == 177]
        assert len(jumps) == 1 and jumps[0].param2 == -1.0
        assert [it.param2 for it in stored if it.command == 178] == [7.5]
    with emulator(autopilot="px4") as emu:
        res = _invoke("upload", "--grid", str(PAPER), "--udp", emu.address, "--method", "exact",
                      "--loop", "forever", "-q")
        assert res.exit_code == 2 and "cannot be expressed for PX4" in res.stderr
        assert emu.mission(0) == ()
