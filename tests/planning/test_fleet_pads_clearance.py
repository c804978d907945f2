"""Take-off pads (one per vehicle) and the one take-off clearance rule the planner and the flight share.

The 0 m event on map B (docs/performance.md, "Fleet flight"): every vehicle climbed and landed at
the one base cell, and the flight's hold counted only vehicles *below* the climber, so a higher
vehicle returning to the base descended onto one climbing there.  Pads put every vertical move on
its own cell, 20 m from any other; the planned tracks of a whole schedule are checked here with the
flight's own separation measure.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest

from mavsurv.flight.fleet_measure import min_separation
from mavsurv.mission.fleet_files import write_fleet_outputs
from mavsurv.mission.fleet_missions import fleet_missions
from mavsurv.mission.items import MavCmd
from mavsurv.planning.fleet.clearance import (
    CLEAR_RADIUS_M,
    Neighbour,
    blocking,
    closest_ahead_m,
    takeoff_clear,
)
from mavsurv.planning.fleet.pads import PAD_SPACING_M, fleet_pads
from mavsurv.planning.fleet.plan import plan_fleet
from mavsurv.planning.fleet.records import FleetPlan
from mavsurv.planning.fleet.tracks import _blocked, clear_takeoffs, sortie_track
from mavsurv.survey.fleet_spec import HORIZONTAL_SEPARATION_M
from mavsurv.survey.grid import king_neighbours
from mavsurv.survey.random_maps import random_patrol_map
from mavsurv.survey.survey_map import SurveyMap

YARD = Path(__file__).resolve().parents[1] / "data" / "fleet" / "yard-fleet-10x10.yaml"
ESTATE = Path(__file__).resolve().parents[2] / "missions" / "estate-fleet-50x50.yaml"


@pytest.mark.parametrize(("seed", "vehicles"), [(1, 3), (2, 4), (3, 6), (4, 3)])
def test_pads_are_distinct_spaced_and_clear_of_no_fly(seed: int, vehicles: int) -> None:
    smap = random_patrol_map(seed, rows=30, cols=30, n_targets=10, n_blocks=8, max_block=6)
    pads = fleet_pads(smap, smap.start, vehicles)
    assert len(pads) == vehicles and len(set(pads)) == vehicles
    size = smap.grid.cell_size_m
    for a, b in combinations(pads, 2):
        assert math.hypot(a[0] - b[0], a[1] - b[1]) * size >= PAD_SPACING_M >= HORIZONTAL_SEPARATION_M
    for p in pads:
        assert p not in smap.no_fly and p not in smap.target_cells
        # a cell away from every no-fly cell: more than the map's margin (below half a cell)
        assert not any(n in smap.no_fly for n in king_neighbours(p))
        assert math.hypot(p[0] - smap.start[0], p[1] - smap.start[1]) * size <= 4 * PAD_SPACING_M  # near the base


def test_too_many_pads_are_refused() -> None:
    smap = random_patrol_map(1, rows=6, cols=6, n_targets=3, n_blocks=0)
    with pytest.raises(ValueError, match="take-off pads"):
        fleet_pads(smap, smap.start, 40)


def _yard_plan() -> tuple[SurveyMap, FleetPlan]:
    smap = SurveyMap.from_yaml(YARD)
    return smap, plan_fleet(smap, seed=0, method="split")


def test_pads_are_in_fleet_json_and_the_missions_take_off_and_land_there(tmp_path: Path) -> None:
    smap, plan = _yard_plan()
    assert plan.pads == fleet_pads(smap, plan.base, plan.spec.vehicles)
    assert plan.pads[0] == plan.base  # the base itself is vehicle 1's pad where it can be one
    write_fleet_outputs(plan, smap, tmp_path, png=False)
    doc = json.loads((tmp_path / "fleet.json").read_text())
    assert [p["sysid"] for p in doc["pads"]] == [1, 2, 3]
    assert [tuple(p["cell"]) for p in doc["pads"]] == list(plan.pads)
    for p in doc["pads"]:
        lat, lon = smap.grid.cell_to_latlon(tuple(p["cell"]))
        assert (p["lat_deg"], p["lon_deg"]) == pytest.approx((lat, lon), abs=1e-7)
    assert FleetPlan.from_dict(doc).pads == plan.pads
    for m in fleet_missions(plan, smap):
        lat, lon = smap.grid.cell_to_latlon(plan.pad_of(m.sortie.sysid))
        take = m.mission.items[0]
        land = [it for it in m.mission.items if it.command == MavCmd.NAV_LAND]
        assert take.command == MavCmd.NAV_TAKEOFF
        assert (take.lat_deg, take.lon_deg) == pytest.approx((lat, lon), abs=1e-6)
        assert len(land) == 1 and (land[0].lat_deg, land[0].lon_deg) == pytest.approx((lat, lon), abs=1e-6)
        assert (m.mission.home_lat_deg, m.mission.home_lon_deg) == pytest.approx((lat, lon), abs=1e-6)


def test_closest_ahead_walks_the_route_only_as_far_as_its_reach() -> None:
    pad = (0.0, 0.0)
    # flying east along y = 30 m from x = -100: the closest point within 60 m is 40 m short of the pad's abeam
    assert closest_ahead_m(pad, (-100.0, 30.0), [(100.0, 30.0)], 60.0) == pytest.approx(math.hypot(40.0, 30.0))
    assert closest_ahead_m(pad, (-100.0, 30.0), [(100.0, 30.0)], 200.0) == pytest.approx(30.0)
    # a turn towards the pad after 20 m
    assert closest_ahead_m(pad, (-20.0, 30.0), [(0.0, 30.0), (0.0, 0.0)], 45.0) == pytest.approx(5.0)
    assert closest_ahead_m(pad, (7.0, 0.0), [], 100.0) == pytest.approx(7.0)  # no route ahead: where it is


def test_the_rule_holds_for_a_lower_vehicle_heading_for_the_pad_only() -> None:
    climb, layer = 40.0, 5.0
    near = Neighbour(closest_ahead_m=CLEAR_RADIUS_M - 1.0, rel_alt_m=30.0, active=True)
    assert blocking(climb, layer, near)
    assert not blocking(climb, layer, Neighbour(CLEAR_RADIUS_M + 1.0, 30.0, True))  # its route stays away
    assert not blocking(climb, layer, Neighbour(CLEAR_RADIUS_M - 1.0, climb + layer, True))  # a layer above
    assert not blocking(climb, layer, Neighbour(0.0, 0.0, False))  # parked
    assert not takeoff_clear(climb, layer, [Neighbour(100.0, 20.0, True), near])


def test_the_rule_holds_for_a_higher_vehicle_descending_where_the_climber_will_fly() -> None:
    """The 0 m event's case: a vehicle above the climber's layer descends onto the climber's way.

    The old rule counted only vehicles below the climber; with one base cell for all, a higher vehicle
    arriving over the base descended through a vehicle climbing there.  Now a vertical move at a pad
    holds a climb whose route passes that pad, whatever the other's height; a vertical move at a pad
    the climber's route keeps away from does not (pads are 20 m apart).
    """
    climb, layer = 30.0, 5.0
    descending = Neighbour(closest_ahead_m=PAD_SPACING_M, rel_alt_m=38.0, active=True, own_pad_ahead_m=0.0,
                           pad_from_route_m=HORIZONTAL_SEPARATION_M)
    assert blocking(climb, layer, descending)
    away = Neighbour(PAD_SPACING_M, 38.0, True, own_pad_ahead_m=0.0, pad_from_route_m=CLEAR_RADIUS_M + 1.0)
    assert not blocking(climb, layer, away)


def _track_samples(plan: FleetPlan, smap: SurveyMap, periods: int) -> dict[int, list[tuple[float, ...]]]:
    """Every vehicle's planned track over ``periods`` periods, sampled each second, as the flight records it."""
    g = smap.grid
    size = g.cell_size_m
    out: dict[int, list[tuple[float, ...]]] = {sid: [] for sid in plan.spec.sysids()}
    for r in range(periods):
        for s in plan.sorties:
            tr = sortie_track(plan, smap, s).shifted(r * plan.schedule_period_s)
            ts = np.arange(tr.t_s[0], tr.land_s + 1.0, 1.0)
            x, y, z, _a = tr.at(ts)
            for t, xi, yi, zi in zip(ts, x, y, z, strict=True):
                lat, lon = g.grid_to_latlon(xi / size, yi / size)
                out[s.sysid].append((float(t), lat, lon, g.alt_m + float(zi), float(zi)))
    for tr in out.values():
        tr.sort()
    return out


@pytest.mark.parametrize("path", [YARD, ESTATE])
def test_the_planned_schedule_is_separated_at_every_instant(path: Path) -> None:
    smap = SurveyMap.from_yaml(path)
    plan = plan_fleet(smap, seed=0, method="split")
    sep = min_separation(_track_samples(plan, smap, 3), plan.spec.layer_m)
    assert sep.together_s > 0
    assert sep.separated, sep


def _others(plan: FleetPlan, smap: SurveyMap, sysid: int) -> list:
    return [sortie_track(plan, smap, o).shifted(r * plan.schedule_period_s)
            for o in plan.sorties if o.sysid != sysid for r in (-1, 0, 1)]


def test_a_takeoff_the_rule_would_hold_moves_earlier_and_is_then_clear() -> None:
    """A take-off timed as another vehicle comes by moves to the latest earlier second where the rule lets it go.

    The estate plan (seed 0, split): vehicle 2's second-period take-off is held by the rule from 3 s
    before its time, and its battery turn leaves it only 4 s to move (it is kept, and the flight holds
    it); with a 60 s swap instead of 180 s it has room, and the planner moves it.
    """
    smap = SurveyMap.from_yaml(ESTATE)
    plan = plan_fleet(smap, seed=0, method="split")
    short = replace(plan, spec=replace(plan.spec, swap_s=60.0))
    held = []
    for i, s in enumerate(short.sorties):
        window = s.takeoff_s + np.arange(-5.0, 6.0)
        if _blocked(short, smap, s, _others(short, smap, s.sysid), window).any():
            held.append(i)
    assert held, "no planned take-off of the estate plan meets the rule's hold"
    cleared = replace(short, sorties=clear_takeoffs(short, smap))
    offset = cleared.sorties[0].join_s - short.sorties[0].join_s  # re-based so that the first take-off is at 0
    for i in held:
        a, b = short.sorties[i], cleared.sorties[i]
        assert b.takeoff_s - offset < a.takeoff_s - 1.0  # moved earlier ...
        assert (b.join_s - offset, b.leave_s - offset) == pytest.approx((a.join_s, a.leave_s))  # ... same loop times
        assert b.duration_s <= plan.spec.endurance_s
        window = b.takeoff_s + np.arange(-5.0, 6.0)
        assert not _blocked(cleared, smap, b, _others(cleared, smap, b.sysid), window).any()  # and clear then
