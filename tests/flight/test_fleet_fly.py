"""A fleet flown on the emulated fleet: 3 vehicles on one port and a port each, relief, a lost drone.

The plan is tests/fleet_hand.py's (two loop slots and a spare over the 10 x 10 yard), so that these
tests do not depend on the planner; the re-plan after a loss is the same plan without the spare.
Sim time is short (a few sim minutes after the schedule starts) at 20x; nothing is timed.
"""

from __future__ import annotations

from dataclasses import replace

import pytest
from fleet_hand import hand_plan

from mavsurv.errors import InputError
from mavsurv.flight.fleet_fly import fly_fleet, one_vehicle_fewer

SPEEDUP = 20.0


def _without_spare(plan):
    """The hand plan for the fleet after losing a vehicle: the two slot vehicles, no spare, no relief."""
    spec = one_vehicle_fewer(plan.spec)
    assert spec.spares == 0 and spec.drones == 2
    sorties = tuple(s for s in plan.sorties if s.role == "primary")
    return replace(plan, spec=spec, sorties=sorties,
                   schedule_period_s=max(s.land_s for s in sorties) + spec.swap_s, solver="hand (re-plan)")


def _check_flight(rep, plan, smap):
    doc = rep.to_json()
    assert set(doc) >= {"targets", "drones", "separation", "phases", "replan"}
    assert [d["sysid"] for d in doc["drones"]] == [1, 2, 3]
    for d in rep.drones:
        assert d["sorties"] >= 1  # the spare (3) relieves slot 1 about 130 s into the schedule
        assert d["distance_m"] > 100.0
        for pct in d["battery_at_landing_pct"]:
            assert pct is not None and 0 < pct < 100
    phase = rep.phases[0]
    assert set(phase.targets) == {t.name for t in smap.targets}
    for name, row in phase.targets.items():
        assert row["visits"] >= 2, name
        assert row["planned_time_lag_s"] == pytest.approx(plan.time_lags_s[name], abs=1e-3)
        assert row["worst_revisit_s"] > 0
    sep = rep.separation
    assert sep.together_s > 0  # two or three were airborne at once
    assert sep.min_vertical_m is not None and sep.min_horizontal_m is not None
    assert sep.separated, sep  # own layers, and no take-off while another is near the base below its layer


def test_fleet_of_three_on_one_port() -> None:
    smap, plan = hand_plan()
    rep = fly_fleet(plan, smap, hours=0.12, speedup=SPEEDUP)
    _check_flight(rep, plan, smap)
    assert rep.replan is None and len(rep.phases) == 1
    # the spare flew slot 1 after the slot vehicle: both watched gate and shed
    assert set(rep.phases[0].targets["gate"]["visits_by_sysid"]) >= {"1", "3"}


def test_fleet_with_a_port_each() -> None:
    smap, plan = hand_plan()
    rep = fly_fleet(plan, smap, hours=0.1, speedup=SPEEDUP, port_per_vehicle=True)
    _check_flight(rep, plan, smap)


def test_losing_a_drone_replans_and_the_others_go_on() -> None:
    smap, plan = hand_plan()
    calls = []

    def replan(spec):
        calls.append(spec)
        return _without_spare(plan)

    rep = fly_fleet(plan, smap, hours=0.2, speedup=SPEEDUP, fail=(2, 60.0), replan=replan)
    assert [(s.drones, s.spares) for s in calls] == [(2, 0)]
    rp = rep.replan
    assert rp is not None and rp["solver"] == "hand (re-plan)"
    assert rp["wall_s"] >= 0 and isinstance(rp["within_5_s"], bool)
    # vehicle 1 was flying slot 1 and keeps it, now from a mission uploaded in flight; the spare (3)
    # takes slot 2 from the ground
    assert rp["sysid_of"] == {"1": 1, "2": 3}
    assert rp["flown_from_the_air"] == [1]
    lost = next(d for d in rep.drones if d["sysid"] == 2)
    assert lost["lost"]
    fail_at = rep.start_s + 60.0
    assert all(f["takeoff_s"] <= fail_at for f in lost["flights"])  # down for good
    assert all(f["land_s"] is not None for f in lost["flights"])
    spare = next(d for d in rep.drones if d["sysid"] == 3)
    assert any(f["takeoff_s"] >= rp["start_s"] - 1.0 for f in spare["flights"])
    after = rep.phases[-1]
    assert after.name == "after-loss" and after.from_s > rp["start_s"]
    for name, row in after.targets.items():
        assert row["visits"] >= 2, name
        assert set(row["visits_by_sysid"]) <= {"1", "3"}  # only the remaining vehicles watch


def test_bad_fleet_flights_are_refused_before_flying() -> None:
    smap, plan = hand_plan()
    with pytest.raises(InputError, match="no vehicle 7"):
        fly_fleet(plan, smap, hours=0.1, fail=(7, 10.0), replan=lambda s: plan)
    with pytest.raises(InputError, match="within the --hours"):
        fly_fleet(plan, smap, hours=0.01, fail=(1, 100.0), replan=lambda s: plan)
    with pytest.raises(InputError, match="re-planner"):
        fly_fleet(plan, smap, hours=0.1, fail=(1, 10.0))
    solo = replace(plan.spec, drones=1, spares=0)
    with pytest.raises(InputError, match="one drone"):
        one_vehicle_fewer(solo)
