"""``upload --fleet DIR`` runs the whole relief schedule on real vehicles (issue 19 items 4 and 5).

The vehicles are an :class:`~mavsurv.emulator.fleet.EmulatedFleet` at 20x (real MAVLink over
loopback); the CLI runs its wall clock x ``--time-scale 20``.  The fleet is the planner's for the
yard map with a 150 s battery (``plan --out``): per 381 s period sysid 1 flies slot 1 then slot 2
(``yard-d1``, ``yard-v1-d2``), sysid 2 slot 2 then slot 1, and the spare (sysid 3) takes over each
slot in turn.  What each vehicle flew is read from the emulator's side by a recorder thread: at each
take-off the mission the vehicle holds, and the mission items it reached while holding it.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.emulator.fault_modes import FaultModes
from mavsurv.emulator.fleet import EmulatedFleet
from mavsurv.mission import formats
from mavsurv.mission.fleet_files import read_fleet_file
from mavsurv.mission.storage import stored_item

YARD = str(Path(__file__).resolve().parents[1] / "data" / "fleet" / "yard-fleet-10x10.yaml")
SPEEDUP = 20.0
#: Schedule seconds run: every take-off before 260 s (period 0's sorties up to sysid 2's second, yard-v2-d1).
HOURS = "0.0722"


@pytest.fixture(scope="module")
def fleet_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("yard150")
    res = CliRunner().invoke(main, ["plan", "--grid", YARD, "--endurance-s", "150", "--out", str(out)])
    assert res.exit_code == 0, res.output
    ff = read_fleet_file(out / "fleet.json")
    home = (*ff.survey_map.grid.cell_to_latlon(ff.plan.base), ff.survey_map.grid.alt_m)
    held = {p.stem: tuple(stored_item(it, "px4") for it in formats.read(p).items) for p in out.glob("*.plan")}
    return out, ff, home, held


class Recorder:
    """From the emulator's side: per sysid, the mission held at each take-off, and the seqs reached on it."""

    def __init__(self, fleet: EmulatedFleet) -> None:
        self.fleet = fleet
        self.takeoffs: dict[int, list[tuple]] = {k: [] for k in fleet.sysids}
        self.reached: dict[tuple[int, tuple], set[int]] = {}
        self._armed = dict.fromkeys(fleet.sysids, False)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            snaps = self.fleet.snapshots()
            for k, snap in snaps.items():
                items = self.fleet.mission(k)
                if snap.armed and not self._armed[k]:
                    self.takeoffs[k].append(items)
                self._armed[k] = snap.armed
                if snap.armed:
                    self.reached.setdefault((k, items), set()).update(snap.reached_seqs)
            time.sleep(0.02)

    def __enter__(self) -> Recorder:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=5)


def _flown(rec: Recorder, held: dict[str, tuple]) -> dict[int, list[str]]:
    """Per sysid, the names of the missions it held at each take-off."""
    names = {v: k for k, v in held.items()}
    return {k: [names.get(items, "?") for items in flights] for k, flights in rec.takeoffs.items()}


def _fleet(ff, home, **kw):
    spec = ff.plan.spec
    return EmulatedFleet(spec.vehicles, speedup=SPEEDUP, home=home, endurance_s=spec.endurance_s,
                         swap_s=spec.swap_s, **kw)


@pytest.mark.parametrize("port_per_vehicle", [False, True], ids=["one-port", "port-each"])
def test_the_relief_schedule_runs_on_the_vehicles(fleet_dir, port_per_vehicle) -> None:
    out, ff, home, held = fleet_dir
    with _fleet(ff, home, port_per_vehicle=port_per_vehicle) as fleet, Recorder(fleet) as rec:
        args = ["upload", "--fleet", str(out), "--time-scale", str(SPEEDUP), "--hours", HOURS, "-q"]
        for a in fleet.addresses:
            args += ["--udp", a]
        res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.output
    flown = _flown(rec, held)
    # each later sortie flew on the vehicle the schedule gives it, holding its own mission
    assert flown == {1: ["yard-d1", "yard-v1-d2"], 2: ["yard-d2", "yard-v2-d1"], 3: ["yard-s1-d1"]}, flown
    for k, names in flown.items():
        for name in names:  # and flew it: past its join point, around its loop, and home
            reached = rec.reached[(k, held[name])]
            assert len(reached) >= len(held[name]) // 2, (k, name, sorted(reached))
    lines = res.stdout.splitlines()
    for k, name in ((1, "yard-v1-d2"), (2, "yard-v2-d1"), (3, "yard-s1-d1")):
        assert any(ln.startswith(f"sysid {k}: {name} period 0 uploaded and verified (") for ln in lines), lines
        assert any(ln.startswith(f"sysid {k}: {name} period 0 started at ") for ln in lines), lines
    assert sum(ln.startswith("sysid 1: landed at ") for ln in lines) == 2
    summary = [ln for ln in lines if " sorties uploaded and verified, " in ln]
    assert [ln.split(" (")[0] for ln in summary] == ["sysid 1", "sysid 2", "sysid 3"]
    assert summary[0].endswith(": 2 sorties uploaded and verified, 2 started, 2 landed")
    assert summary[2].endswith(": 1 sorties uploaded and verified, 1 started, 1 landed")


def test_a_vehicle_that_nacks_its_second_sortie_is_reported_and_the_others_fly_on(fleet_dir) -> None:
    out, ff, home, held = fleet_dir
    faults = {2: FaultModes(nack_at=0, nack_after_uploads=1)}  # takes yard-d2, refuses yard-v2-d1
    with _fleet(ff, home, faults=faults) as fleet, Recorder(fleet) as rec:
        res = CliRunner().invoke(main, ["upload", "--fleet", str(out), "--udp", fleet.addresses[0], "--time-scale",
                                        str(SPEEDUP), "--hours", HOURS, "-q", "--retries", "1"])
        assert fleet.mission(2) == held["yard-d2"]  # it never held the refused one
    assert res.exit_code == 11, res.output
    flown = _flown(rec, held)
    assert flown == {1: ["yard-d1", "yard-v1-d2"], 2: ["yard-d2"], 3: ["yard-s1-d1"]}, flown
    err = res.stderr.strip().splitlines()
    assert err[0].startswith("mavsurv: error: sysid 2 (at ") and "yard-v2-d1 period 0: upload failed: " in err[0]
    assert "MAV_MISSION_ERROR" in err[0]
    assert err[-1] == "mavsurv: error: 1 of 3 vehicles failed (sysid 2); exit 11 = 10 + vehicles failed"
    assert not any(ln.startswith("sysid 2: yard-v2-d1 period 0 started") for ln in res.stdout.splitlines())
