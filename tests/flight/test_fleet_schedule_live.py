"""``upload --fleet DIR`` runs the whole relief schedule on real vehicles (issue 19 items 4 and 5).

The vehicles are an :class:`~mavsurv.emulator.fleet.EmulatedFleet` at 20x (real MAVLink over
loopback); the CLI runs its wall clock x ``--time-scale 20``.  The fleet is the planner's for the
yard map with a 150 s battery (``plan --out``): per 381 s period sysid 1 flies slot 1 then slot 2
(``yard-d1``, ``yard-v1-d2``), sysid 2 slot 2 then slot 1, and the spare (sysid 3) takes over each
slot in turn.  What each vehicle flew is read from the emulator's side by a recorder thread: at each
take-off the mission the vehicle holds, and the mission items it reached while holding it.
"""

from __future__ import annotations

import pytest
from click.testing import CliRunner
from fleet_live import SPEEDUP, Recorder, emulated, flew_new_loops, flown_names, new_missions, yard150

from mavsurv.cli import main
from mavsurv.emulator.fault_modes import FaultModes

#: Schedule seconds run: every take-off before 280 s (period 0 up to sysid 2's second sortie, yard-v2-d1, planned at
#: 254 s: 26 s for a take-off held at the base; the next, yard-s1-d2, is planned at 327 s).
HOURS = "0.0778"


@pytest.fixture(scope="module")
def fleet_dir(tmp_path_factory):
    return yard150(tmp_path_factory.mktemp("yard150"))


@pytest.mark.parametrize("port_per_vehicle", [False, True], ids=["one-port", "port-each"])
def test_the_relief_schedule_runs_on_the_vehicles(fleet_dir, port_per_vehicle) -> None:
    out, ff, home, held = fleet_dir
    with emulated(ff, home, port_per_vehicle=port_per_vehicle) as fleet, Recorder(fleet) as rec:
        args = ["upload", "--fleet", str(out), "--time-scale", str(SPEEDUP), "--hours", HOURS, "-q"]
        for a in fleet.addresses:
            args += ["--udp", a]
        res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.output
    flown = flown_names(rec, held)
    # each later sortie flew on the vehicle the schedule gives it, holding its own mission
    assert flown == {1: ["yard-d1", "yard-v1-d2"], 2: ["yard-d2", "yard-v2-d1"], 3: ["yard-s1-d1"]}, flown
    for k, names in flown.items():
        for name in names:  # and flew it: past its join point, around its loop, and home
            reached = rec.reached[(k, held[name])]
            assert len(reached) >= len(held[name]) // 2, (k, name, sorted(reached))
    lines = res.stdout.splitlines()
    for k, name in ((1, "yard-v1-d2"), (2, "yard-v2-d1"), (3, "yard-s1-d1")):
        assert any(ln.startswith(f"vehicle {k}: {name} period 0 uploaded and verified (") for ln in lines), lines
        assert any(ln.startswith(f"vehicle {k} took off at ") and f" for {name} period 0, planned " in ln for ln in lines), lines
    assert sum(ln.startswith("vehicle 1 landed at ") for ln in lines) == 2
    summary = [ln for ln in lines if " sorties uploaded and verified, " in ln]
    assert [ln.split(" (")[0] for ln in summary] == ["sysid 1", "sysid 2", "sysid 3"]
    assert summary[0].endswith(": 2 sorties uploaded and verified, 2 started, 2 landed")
    assert summary[2].endswith(": 1 sorties uploaded and verified, 1 started, 1 landed")


def test_a_vehicle_that_nacks_its_second_sortie_is_reported_and_the_others_fly_on(fleet_dir) -> None:
    out, ff, home, held = fleet_dir
    faults = {2: FaultModes(nack_at=0, nack_after_uploads=1)}  # takes yard-d2, refuses yard-v2-d1
    with emulated(ff, home, faults=faults) as fleet, Recorder(fleet) as rec:
        res = CliRunner().invoke(main, ["upload", "--fleet", str(out), "--udp", fleet.addresses[0], "--time-scale",
                                        str(SPEEDUP), "--hours", HOURS, "-q", "--retries", "1"])
        assert fleet.mission(2) == held["yard-d2"]  # it never held the refused one
    assert res.exit_code == 11, res.output
    flown = flown_names(rec, held)
    assert flown == {1: ["yard-d1", "yard-v1-d2"], 2: ["yard-d2"], 3: ["yard-s1-d1"]}, flown
    err = res.stderr.strip().splitlines()
    assert err[0].startswith("mavsurv: error: sysid 2 (at ") and "yard-v2-d1 period 0: upload failed: " in err[0]
    assert "MAV_MISSION_ERROR" in err[0]
    assert err[-1] == "mavsurv: error: 1 of 3 vehicles failed (sysid 2); exit 11 = 10 + vehicles failed"
    assert not any(ln.startswith("vehicle 2 took off") and "yard-v2-d1" in ln for ln in res.stdout.splitlines())


def test_a_vehicle_silent_in_flight_replans_and_the_others_fly_the_new_loops(fleet_dir) -> None:
    out, ff, home, _held = fleet_dir
    new = new_missions(ff, lost=2)
    with emulated(ff, home) as fleet, Recorder(fleet, mute=(2, 90.0)) as rec:  # sysid 2 falls silent on yard-d2
        res = CliRunner().invoke(main, ["upload", "--fleet", str(out), "--udp", fleet.addresses[0], "--time-scale",
                                        str(SPEEDUP), "--hours", "0.1", "-q", "--replan-on-loss",
                                        "--heartbeat-timeout-s", "4"])
    assert res.exit_code == 11, res.output  # the lost vehicle counts as failed
    lines = res.stdout.splitlines()
    assert any(ln.startswith("vehicle 2 is lost at ") and ln.endswith("re-planning for 2 vehicles") for ln in lines)
    assert any(ln.startswith("re-plan: 2 drones + 0 spares by split in ") for ln in lines), lines
    flew_new_loops(rec, new, (1, 3))
    assert "mavsurv: error: sysid 2 (at " in res.stderr and "lost: no HEARTBEAT for over 4 s (wall)" in res.stderr


def test_ctrl_c_stops_the_schedule_cleanly_with_a_summary(fleet_dir) -> None:
    import signal
    import subprocess
    import sys

    out, ff, home, held = fleet_dir
    with emulated(ff, home) as fleet, Recorder(fleet) as rec:
        proc = subprocess.Popen([sys.executable, "-m", "mavsurv", "upload", "--fleet", str(out), "--udp",
                                 fleet.addresses[0], "--time-scale", str(SPEEDUP), "-q"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        seen = []
        for line in proc.stdout:  # until the first take-off
            seen.append(line.rstrip("\n"))
            if " took off at " in line:
                break
        proc.send_signal(signal.SIGINT)
        rest, err = proc.communicate(timeout=60)
    lines = seen + rest.splitlines()
    assert proc.returncode == 130, (lines, err)
    assert "Traceback" not in err
    assert "mavsurv: stopped (Ctrl-C) at " in err
    summary = [ln for ln in lines if " sorties uploaded and verified, " in ln]
    assert [ln.split(" (")[0] for ln in summary] == ["sysid 1", "sysid 2", "sysid 3"]
    assert summary[0].endswith(": 1 sorties uploaded and verified, 1 started, 0 landed")
    assert flown_names(rec, held)[1] == ["yard-d1"] and not rec.takeoffs[3]  # nothing started after the stop


def test_a_first_sortie_refused_starts_nobody_unless_start_partial(fleet_dir) -> None:
    out, ff, home, held = fleet_dir
    with emulated(ff, home, faults={1: FaultModes(nack_at=0)}) as fleet:
        res = CliRunner().invoke(main, ["upload", "--fleet", str(out), "--udp", fleet.addresses[0], "--time-scale",
                                        str(SPEEDUP), "-q", "--retries", "1"])
        assert res.exit_code == 11, res.output
        assert "mavsurv: nothing started (sysid 1 failed; --start-partial starts the others)" in res.stderr
        assert not any(" took off at " in ln for ln in res.stdout.splitlines())
        assert not any(fleet.snapshot(k).armed for k in (1, 2, 3))
        assert fleet.mission(1) == () and fleet.mission(2) == held["yard-d2"] and fleet.mission(3) == held["yard-s1-d1"]


def test_schedule_options_that_do_not_go_together_exit_2_before_any_vehicle(fleet_dir) -> None:
    out = str(fleet_dir[0])
    run = CliRunner().invoke
    for args, said in (
        (["--first-sorties-only", "--hours", "1"], "--hours and --replan-on-loss run the schedule"),
        (["--no-start", "--replan-on-loss"], "--hours and --replan-on-loss run the schedule"),
        (["--heartbeat-timeout-s", "3"], "--heartbeat-timeout-s goes with --replan-on-loss"),
        (["--no-verify"], "--no-verify goes with --first-sorties-only or --no-start"),
    ):
        res = run(main, ["upload", "--fleet", out, "--udp", "127.0.0.1:9", *args])
        assert res.exit_code == 2 and said in res.stderr, (args, res.output)
    res = run(main, ["upload", "x.plan", "--udp", "127.0.0.1:9", "--hours", "1"])
    assert res.exit_code == 2 and "go with --fleet" in res.stderr
    res = run(main, ["watch", "--udp", "127.0.0.1:9", "--hours", "1"])
    assert res.exit_code == 2 and "--hours and --time-scale go with --fleet --replan-on-loss" in res.stderr
