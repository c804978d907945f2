"""The planner's yard fleet with a 150 s battery, flown on an emulated fleet, and a recorder of what each vehicle flew.

Shared by the live-schedule tests of ``upload --fleet`` and ``watch --fleet`` (tests/flight/): the fleet
directory is ``plan --out`` of tests/data/fleet/yard-fleet-10x10.yaml with ``--endurance-s 150``; the
recorder watches the emulator's side (the mission held at each take-off, the items reached on it).
"""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path

from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.emulator.fleet import EmulatedFleet
from mavsurv.mission import formats
from mavsurv.mission.fleet_files import read_fleet_file
from mavsurv.mission.storage import stored_item

YARD = str(Path(__file__).resolve().parent / "data" / "fleet" / "yard-fleet-10x10.yaml")
SPEEDUP = 20.0


def yard150(out: Path):
    """``plan --out OUT`` of the yard fleet with a 150 s battery: (out, fleet file, home, mission items by name)."""
    res = CliRunner().invoke(main, ["plan", "--grid", YARD, "--endurance-s", "150", "--out", str(out)])
    assert res.exit_code == 0, res.output
    ff = read_fleet_file(out / "fleet.json")
    home = (*ff.survey_map.grid.cell_to_latlon(ff.plan.base), ff.survey_map.grid.alt_m)
    held = {p.stem: tuple(stored_item(it, "px4") for it in formats.read(p).items) for p in out.glob("*.plan")}
    return out, ff, home, held


def emulated(ff, home, **kw) -> EmulatedFleet:
    """The plan's vehicles at :data:`SPEEDUP`, with its battery and swap time."""
    spec = ff.plan.spec
    return EmulatedFleet(spec.vehicles, speedup=SPEEDUP, home=home, endurance_s=spec.endurance_s,
                         swap_s=spec.swap_s, **kw)


class Recorder:
    """From the emulator's side: per sysid, the mission held at each take-off, and the seqs reached on it."""

    def __init__(self, fleet: EmulatedFleet, mute: tuple[int, float] | None = None) -> None:
        self.fleet = fleet
        self.mute = mute  # (sysid, sim s): that vehicle falls silent then (no HEARTBEAT, nothing)
        self.takeoffs: dict[int, list[tuple]] = {k: [] for k in fleet.sysids}
        self.reached: dict[tuple[int, tuple], set[int]] = {}
        self._armed = dict.fromkeys(fleet.sysids, False)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            snaps = self.fleet.snapshots()
            if self.mute is not None and self.fleet.sim_time_s() >= self.mute[1]:
                self.fleet.vehicle(self.mute[0]).muted_until_s = math.inf
                self.mute = None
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


def flown_names(rec: Recorder, held: dict[str, tuple]) -> dict[int, list[str]]:
    """Per sysid, the names of the missions it held at each take-off."""
    names = {v: k for k, v in held.items()}
    return {k: [names.get(items, "?") for items in flights] for k, flights in rec.takeoffs.items()}


def new_missions(ff, lost: int):
    """The re-plan after losing vehicle ``lost``, as the CLI makes it (split, deterministic), stored as PX4 keeps
    it: flown from the remaining vehicles' pads, for each way the new plan's system ids may go to them (the
    airborne ones first, which only the flight knows); keys ``NAME@order``."""
    from itertools import permutations

    from mavsurv.flight.fleet_replan import on_pads, one_vehicle_fewer, replanner
    from mavsurv.mission.fleet_missions import fleet_missions

    plan2 = replanner(ff.survey_map, speed_m_s=ff.plan.speed_m_s, hold_s=ff.plan.hold_s)(
        one_vehicle_fewer(ff.plan.spec))
    remaining = [k for k in ff.plan.spec.sysids() if k != lost]
    out = {}
    for order in permutations(remaining, len(plan2.spec.sysids())):
        flown = on_pads(ff.plan, plan2, dict(zip(plan2.spec.sysids(), order, strict=True)), ff.survey_map)
        out.update({f"{sm.name}@{order}": tuple(stored_item(it, "px4") for it in sm.mission.items)
                    for sm in fleet_missions(flown, ff.survey_map)})
    return out


def flew_new_loops(rec, new, sysids):
    """Each of ``sysids`` reached many items of a mission of the new plan while holding it."""
    for k in sysids:
        flown = {name: len(rec.reached.get((k, items), ())) for name, items in new.items()}
        assert max(flown.values()) >= 8, (k, flown)
