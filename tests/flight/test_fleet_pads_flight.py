"""A planned fleet flown on the emulated fleet from its pads: the take-off rule agrees with the plan, separation holds.

The plan is plan_fleet's for tests/data/fleet/yard-fleet-10x10.yaml (2 drones + 1 spare): every
vehicle is homed at its own pad, and the flight holds a take-off by the same rule
(mavsurv/planning/fleet/clearance.py) the planner timed the schedule with, so no take-off is held
beyond the start latency.  Real MAVLink over loopback; nothing is timed in wall seconds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mavsurv.flight.fleet_fly import fly_fleet
from mavsurv.flight.fleet_vehicle import route_ahead
from mavsurv.flight.timelag import horizontal_distance_m, local_xy
from mavsurv.mission.fleet_missions import fleet_missions
from mavsurv.mission.items import MavCmd
from mavsurv.planning.fleet.clearance import closest_ahead_m
from mavsurv.planning.fleet.plan import plan_fleet
from mavsurv.planning.fleet.tracks import _route_ahead, sortie_track
from mavsurv.survey.survey_map import SurveyMap

YARD = Path(__file__).resolve().parents[1] / "data" / "fleet" / "yard-fleet-10x10.yaml"


def test_the_flights_route_ahead_is_the_planned_one() -> None:
    """On a sortie's take-off leg, the flight's route ahead (mission from MISSION_CURRENT) is the planner's."""
    smap = SurveyMap.from_yaml(YARD)
    plan = plan_fleet(smap, seed=0, method="split")
    g = smap.grid
    size = g.cell_size_m
    for sm in fleet_missions(plan, smap):
        tr = sortie_track(plan, smap, sm.sortie)
        items = sm.mission.items
        wps = [i for i, it in enumerate(items) if it.command == MavCmd.NAV_WAYPOINT]
        pad = g.cell_to_latlon(plan.pad_of(sm.sortie.sysid))
        for k in (1, 2):  # flying to the k-th waypoint, half-way there from the previous one
            prev = items[wps[k - 1]]
            nxt = items[wps[k]]
            here = ((prev.lat_deg + nxt.lat_deg) / 2, (prev.lon_deg + nxt.lon_deg) / 2)
            probe = (pad[0] + 1e-4, pad[1])  # a point ~11 m north of the pad: some other vehicle's pad
            branches = route_ahead(sm.mission, wps[k], probe)
            flight = min(closest_ahead_m((0.0, 0.0), local_xy(probe, here), br, 80.0) for br in branches)
            # the planner's: the same instant on the planned track (its position between those two cells)
            cells = [g.latlon_to_cell(it.lat_deg, it.lon_deg) for it in (prev, nxt)]
            t = next(float(tr.t_s[j]) for j in range(len(tr.t_s) - 1)
                     if (tr.x_m[j], tr.y_m[j]) == (cells[0][0] * size, cells[0][1] * size)
                     and (tr.x_m[j + 1], tr.y_m[j + 1]) == (cells[1][0] * size, cells[1][1] * size))
            t += 0.5 * size * float(np.hypot(cells[1][0] - cells[0][0], cells[1][1] - cells[0][1])) / plan.speed_m_s
            x, y, _z, _a = tr.at(np.array([t]))
            pr, pc = g.latlon_to_grid(*probe)
            planner = closest_ahead_m((pr * size, pc * size), (float(x[0]), float(y[0])), _route_ahead(tr, t), 80.0)
            assert flight == pytest.approx(planner, abs=0.5), (sm.name, k)


@pytest.mark.parametrize("port_per_vehicle", [False, True])
def test_a_planned_fleet_flies_from_its_pads_unheld_and_separated(port_per_vehicle: bool) -> None:
    smap = SurveyMap.from_yaml(YARD)
    plan = plan_fleet(smap, seed=0, method="split")
    spare_takeoff = min(s.takeoff_s for s in plan.sorties if s.role == "spare")
    lines: list[str] = []
    rep = fly_fleet(plan, smap, hours=(spare_takeoff + 240.0) / 3600.0, speedup=20.0,
                    port_per_vehicle=port_per_vehicle, status=lines.append)
    doc = rep.to_json()
    sep = rep.separation
    assert sep.together_s > 0 and sep.separated, sep
    assert [d["sysid"] for d in doc["drones"]] == [1, 2, 3]
    for d in rep.drones:
        sid = d["sysid"]
        assert d["sorties"] >= 1, sid  # the spare too: it relieved slot 1
        assert any(f"vehicle {sid} took off" in ln for ln in lines)
        # the flight's take-off hold (the planner's rule) did not hold it past the start latency: a hold
        # lasts while another vehicle passes (tens of sim seconds); the start itself takes about one
        assert d["late_start_max_s"] is not None and d["late_start_max_s"] < 4.0, (sid, d["late_start_max_s"])
    for sid in plan.spec.sysids():
        _t, lat0, lon0, _alt, rel = rep.tracks[sid][0]  # on the ground at its home before anything started
        lat, lon = smap.grid.cell_to_latlon(plan.pad_of(sid))
        assert rel < 0.5 and horizontal_distance_m(lat0, lon0, lat, lon) < 1.0, sid
