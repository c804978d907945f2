"""`mavsurv upload --fleet DIR` (issue 19 item 4) over loopback against emulated vehicles, each its own sysid.

Three emulators, sysids 1-3, each on its own port (one --udp per vehicle); one of them NACKs
(FaultModes.nack_at): the other two hold and fly their missions, the report names the failed one and
the exit status counts it (10 + vehicles failed).
"""

from __future__ import annotations

import sys
from contextlib import ExitStack
from pathlib import Path

import pytest
from click.testing import CliRunner

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from fleet_hand import hand_plan

from mavsurv.cli import main
from mavsurv.emulator import Emulator, FaultModes
from mavsurv.link.address import parse_address
from mavsurv.link.fleet_upload import fleet_jobs, upload_fleet
from mavsurv.mission.fleet_files import read_fleet_file, write_fleet_outputs
from mavsurv.mission.items import MavCmd
from mavsurv.mission.storage import stored_item

SPEEDUP = 50.0


@pytest.fixture(scope="module")
def fleet_dir(tmp_path_factory):
    smap, plan = hand_plan()
    out = tmp_path_factory.mktemp("fleet")
    write_fleet_outputs(plan, smap, out)
    home = (*smap.grid.cell_to_latlon(plan.base), smap.grid.alt_m)
    return out, home


def _emulators(stack, home, faults=None):
    faults = faults or {}
    return [stack.enter_context(Emulator(sysid=k, home=home, speedup=SPEEDUP, faults=faults.get(k)))
            for k in (1, 2, 3)]


def _holds(emu, mission):
    """The vehicle holds exactly the mission (as PX4 stores each item)."""
    return emu.mission() == tuple(stored_item(it, "px4") for it in mission.items)


def test_three_vehicles_each_get_their_own_mission_verified_and_started(fleet_dir):
    out, home = fleet_dir
    ff = read_fleet_file(out / "fleet.json")
    with ExitStack() as stack:
        emus = _emulators(stack, home)
        args = ["upload", "--fleet", str(out), "--first-sorties-only", "--time-scale", str(SPEEDUP), "-q"]
        for e in emus:
            args += ["--udp", e.address]
        res = CliRunner().invoke(main, args)
        assert res.exit_code == 0, res.output
        lines = res.stdout.strip().splitlines()
        assert [ln.split(" (")[0] for ln in lines] == ["sysid 1", "sysid 2", "sysid 3"]
        assert all("verified" in ln and "armed and started" in ln for ln in lines), lines
        jobs = fleet_jobs(ff, [parse_address("udp", e.address) for e in emus])
        for emu, job in zip(emus, jobs, strict=True):
            assert _holds(emu, job.mission), job.name
            assert emu.wait_until(lambda s: s.armed and s.mode in ("AUTO", "MISSION"), timeout_s=20)
        # each flies on its own layer: the take-off item's altitude is the sysid's
        assert [emu.mission()[0].z for emu in emus] == [20.0, 25.0, 30.0]
        assert [emu.mission()[0].command for emu in emus] == [MavCmd.NAV_TAKEOFF] * 3
        # the spare (sysid 3) is started at its schedule offset (132.7 s, 2.7 s of wall time at 50x), not before
        started = float(lines[2].split("armed and started at +")[1].split(" s")[0])
        assert lines[2].endswith("(schedule 132.7 s)") and started >= 132.7


def test_one_vehicle_nacks_the_others_succeed_and_the_report_names_it(fleet_dir):
    out, home = fleet_dir
    with ExitStack() as stack:
        emus = _emulators(stack, home, faults={2: FaultModes(nack_at=3)})
        args = ["upload", "--fleet", str(out), "--no-start", "--retries", "1", "-q"]
        for e in emus:
            args += ["--udp", e.address]
        res = CliRunner().invoke(main, args)
        assert res.exit_code == 11, res.output  # 10 + one vehicle failed
        ok = res.stdout.strip().splitlines()
        assert [ln.split(" (")[0] for ln in ok] == ["sysid 1", "sysid 3"]
        assert all("verified" in ln and "started" not in ln for ln in ok)
        err = res.stderr.strip().splitlines()
        assert len(err) == 2
        assert err[0].startswith(f"mavsurv: error: sysid 2 (yard-d2 at {parse_address('udp', emus[1].address)}): MissionRejected")
        assert "MAV_MISSION_ERROR" in err[0]
        assert err[1] == "mavsurv: error: 1 of 3 vehicles failed (sysid 2); exit 11 = 10 + vehicles failed"
        assert emus[1].mission() == ()  # never reported as holding what it refused
        assert emus[0].mission() and emus[2].mission()
        assert not any(e.snapshot().armed for e in emus)


def test_with_a_failure_nobody_is_started_unless_start_partial(fleet_dir):
    out, home = fleet_dir
    ff = read_fleet_file(out / "fleet.json")
    with ExitStack() as stack:
        emus = _emulators(stack, home, faults={1: FaultModes(nack_at=0)})
        jobs = fleet_jobs(ff, [parse_address("udp", e.address) for e in emus])
        results = upload_fleet(jobs, time_scale=SPEEDUP, timeout_s=5)
        assert [r.failed for r in results] == [True, False, False]
        assert all("not started (sysid 1 failed" in r.uploaded for r in results[1:])
        assert not any(e.snapshot().armed for e in emus)
        results = upload_fleet(jobs, time_scale=SPEEDUP, timeout_s=5, start_partial=True)
        assert [r.failed for r in results] == [True, False, False]
        assert [r.started_s is not None for r in results] == [False, True, True]
        assert emus[1].wait_until(lambda s: s.armed, timeout_s=20)


def test_a_silent_vehicle_is_a_failure_of_that_vehicle_only(fleet_dir):
    out, home = fleet_dir
    ff = read_fleet_file(out / "fleet.json")
    with ExitStack() as stack:
        emus = [stack.enter_context(Emulator(sysid=k, home=home, speedup=SPEEDUP)) for k in (1, 3)]
        # sysid 2 is expected on the first emulator's port, where only sysid 1 answers
        addrs = [parse_address("udp", a) for a in (emus[0].address, emus[0].address, emus[1].address)]
        results = upload_fleet(fleet_jobs(ff, addrs), start=False, timeout_s=2)
        assert [r.failed for r in results] == [False, True, False]
        assert results[1].line().startswith(f"sysid 2 (yard-d2 at {addrs[1]}): ") and "LinkTimeout" in results[1].line()


def test_fleet_input_errors_exit_2_before_any_vehicle(tmp_path, fleet_dir):
    out, _ = fleet_dir
    run = CliRunner().invoke
    res = run(main, ["upload", "--fleet", str(tmp_path), "--udp", "127.0.0.1:9"])
    assert res.exit_code == 2 and "no fleet.json there" in res.stderr
    res = run(main, ["upload", "--fleet", str(out), "--udp", "127.0.0.1:9", "--udp", "127.0.0.1:10"])
    assert res.exit_code == 2 and "2 addresses for 3 vehicles" in res.stderr
    res = run(main, ["upload", "--fleet", str(out), "--udpin", "14550"])
    assert res.exit_code == 2 and "--udpin cannot be used with --fleet" in res.stderr
    import shutil

    gone = tmp_path / "gone"
    shutil.copytree(out, gone)
    (gone / "yard-d2.plan").unlink()
    with Emulator(sysid=1) as emu:  # a mission file missing: refused before any vehicle is contacted
        res = run(main, ["upload", "--fleet", str(gone), "--udp", emu.address])
        assert res.exit_code == 2, res.output
        assert res.stderr.strip().splitlines()[-1].startswith(f"mavsurv: error: {gone / 'yard-d2.plan'}: cannot read")
        assert emu.mission() == ()
    res = run(main, ["upload", "x.plan", "--udp", "127.0.0.1:9", "--udp", "127.0.0.1:10"])
    assert res.exit_code == 2 and "--udp is given once" in res.stderr
    res = run(main, ["upload", "x.plan", "--udp", "127.0.0.1:9", "--no-start"])
    assert res.exit_code == 2 and "go with --fleet" in res.stderr


def test_one_port_for_the_whole_fleet_like_a_mesh_radio(fleet_dir):
    from mavsurv.emulator.fleet import EmulatedFleet

    out, home = fleet_dir
    ff = read_fleet_file(out / "fleet.json")
    with EmulatedFleet(3, speedup=SPEEDUP, home=home) as fleet:
        assert len(fleet.addresses) == 1
        res = CliRunner().invoke(main, ["upload", "--fleet", str(out), "--udp", fleet.addresses[0],
                                        "--first-sorties-only", "--time-scale", str(SPEEDUP), "-q"])
        assert res.exit_code == 0, res.output
        lines = res.stdout.strip().splitlines()
        assert [ln.split(" (")[0] for ln in lines] == ["sysid 1", "sysid 2", "sysid 3"]
        assert all("verified" in ln and "armed and started" in ln for ln in lines), lines
        jobs = fleet_jobs(ff, [parse_address("udp", fleet.addresses[0])])
        for job in jobs:  # each sysid holds its own mission, not a neighbour's
            assert fleet.mission(job.sysid) == tuple(stored_item(it, "px4") for it in job.mission.items)
            assert fleet.wait_until(job.sysid, lambda s: s.armed, timeout_s=20)
        assert [fleet.mission(k)[0].z for k in (1, 2, 3)] == [20.0, 25.0, 30.0]


def test_a_fleet_vehicle_that_nacks_is_named_with_a_port_each_and_on_one_port(fleet_dir):
    from mavsurv.emulator.fleet import EmulatedFleet

    out, home = fleet_dir
    with EmulatedFleet(3, speedup=SPEEDUP, home=home, port_per_vehicle=True,
                       faults={3: FaultModes(nack_at=5)}) as fleet:
        args = ["upload", "--fleet", str(out), "--no-start", "-q"]
        for a in fleet.addresses:
            args += ["--udp", a]
        res = CliRunner().invoke(main, args)
        assert res.exit_code == 11, res.output
        assert [ln.split(" (")[0] for ln in res.stdout.strip().splitlines()] == ["sysid 1", "sysid 2"]
        err = res.stderr.strip().splitlines()
        assert err[0].startswith("mavsurv: error: sysid 3 (yard-s1-d1 at ") and "MAV_MISSION_ERROR" in err[0]
        assert fleet.mission(3) == () and fleet.mission(1) and fleet.mission(2)
    with EmulatedFleet(3, speedup=SPEEDUP, home=home, faults={2: FaultModes(nack_at=0)}) as fleet:
        res = CliRunner().invoke(main, ["upload", "--fleet", str(out), "--udp", fleet.addresses[0], "--no-start",
                                        "-q"])
        assert res.exit_code == 11, res.output
        assert "mavsurv: error: sysid 2 (yard-d2 at " in res.stderr
        assert fleet.mission(2) == () and fleet.mission(1) and fleet.mission(3)


def test_ardupilot_vehicles_get_their_numbering_and_read_back(fleet_dir):
    out, home = fleet_dir
    ff = read_fleet_file(out / "fleet.json")
    with ExitStack() as stack:
        emus = [stack.enter_context(Emulator(sysid=k, home=home, speedup=SPEEDUP, autopilot="ardupilot"))
                for k in (1, 2, 3)]
        results = upload_fleet(fleet_jobs(ff, [parse_address("udp", e.address) for e in emus]), start=False)
        assert [r.failed for r in results] == [False, False, False], [r.line() for r in results]
        for emu, r in zip(emus, results, strict=True):
            held = emu.mission()
            assert r.uploaded.startswith("ardupilot mission, ") and "verified" in r.uploaded
            sent = r.job.mission.items  # in ArduPilot's numbering: the home slot at seq 0, then the take-off
            assert r.job.mission.autopilot == "ardupilot" and len(held) == len(sent)
            assert held[1].command == MavCmd.NAV_TAKEOFF and held[1].z == sent[1].z
