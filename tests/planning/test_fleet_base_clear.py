"""Base clearance: no take-off at the one base is scheduled within the clearance of a landing there.

The flight holds a take-off while another vehicle is over the base (mavsurv/flight/fleet_fly.py),
so a take-off timed at a landing would join late; the schedule moves such a take-off earlier
and the vehicle holds at its join point (relief.py, "Base clearance")."""

from __future__ import annotations

from collections.abc import Sequence

import pytest

from mavsurv.planning.fleet.costs import FleetCosts
from mavsurv.planning.fleet.plan import BASE_CLEAR_S, base_clear_s, plan_fleet
from mavsurv.planning.fleet.records import Sortie
from mavsurv.planning.fleet.relief import SlotTiming, best_cycle, sorties_for
from mavsurv.survey.fleet_spec import FleetSpec
from mavsurv.survey.random_maps import random_patrol_map


def _conflicts(sorties: Sequence[Sortie], period_s: float, clear_s: Sequence[float],
               after_s: float) -> list[tuple[Sortie, float, float]]:
    """(sortie, landing) pairs of different vehicles, the sortie's take-off within the clearance of the landing."""
    out = []
    for s in sorties:
        for o in sorties:
            if o.sysid == s.sysid:
                continue
            for r in range(-2, 3):
                land = o.land_s + r * period_s
                c = clear_s[o.slot - 1]
                if land - c < s.takeoff_s - 1e-6 and s.takeoff_s < land + after_s - 1e-6:
                    out.append((s, land, c))
    return out


def _turn_ok(sorties: Sequence[Sortie], period_s: float, spec: FleetSpec) -> bool:
    spans: dict[int, list[tuple[float, float]]] = {}
    for r in range(2):
        for s in sorties:
            spans.setdefault(s.sysid, []).append((s.takeoff_s + r * period_s, s.land_s + r * period_s))
    for sp in spans.values():
        sp.sort()
        if any(take < land + spec.swap_s - 1e-6 for (_a, land), (take, _b) in zip(sp, sp[1:], strict=False)):
            return False
    return True


def test_a_takeoff_at_a_landing_moves_earlier_and_holds_at_its_join() -> None:
    # two slots, one spare, no swap: a spare's take-off falls `out + back` = 15 s before the landing
    slot = SlotTiming(lap_s=300.0, out_s=5.0, back_s=10.0, passes={"t": [0.0]}, weights={"t": 1.0})
    slot2 = SlotTiming(lap_s=300.0, out_s=5.0, back_s=10.0, passes={"u": [0.0]}, weights={"u": 1.0})
    spec = FleetSpec(drones=2, endurance_s=1200.0, swap_s=0.0, spares=1)
    cycle = best_cycle([slot, slot2], spec)
    plain, period = sorties_for([slot, slot2], cycle, spec, [0, 0])
    assert _conflicts(plain, period, [40.0, 40.0], 5.0)  # the case this guards against
    cleared, period2 = sorties_for([slot, slot2], cycle, spec, [0, 0], clear_s=40.0, after_s=5.0)
    assert period2 == period
    assert not _conflicts(cleared, period, [40.0, 40.0], 5.0)
    assert _turn_ok(cleared, period, spec)
    shift = cleared[0].join_s - plain[0].join_s  # the whole schedule moves so the first take-off is at 0
    assert min(s.takeoff_s for s in cleared) == 0.0
    for a, b in zip(plain, cleared, strict=True):
        # join, loop and landing unchanged (so are the lags): only the take-off moves earlier
        assert (b.join_s, b.leave_s, b.land_s) == pytest.approx((a.join_s + shift, a.leave_s + shift, a.land_s + shift))
        assert b.takeoff_s <= a.takeoff_s + shift + 1e-9
        assert b.duration_s <= spec.endurance_s
    assert any(b.takeoff_s < a.takeoff_s + shift - 1.0 for a, b in zip(plain, cleared, strict=True))


def test_a_takeoff_that_would_outlast_the_battery_keeps_its_time() -> None:
    slot = SlotTiming(lap_s=300.0, out_s=5.0, back_s=10.0, passes={"t": [0.0]}, weights={"t": 1.0})
    spec = FleetSpec(drones=2, endurance_s=320.0, swap_s=0.0, spares=1)  # one lap + legs = 315 s: no room
    cycle = best_cycle([slot, slot], spec)
    plain, _p = sorties_for([slot, slot], cycle, spec, [0, 0])
    cleared, _p = sorties_for([slot, slot], cycle, spec, [0, 0], clear_s=40.0, after_s=5.0)
    assert cleared == plain


@pytest.mark.parametrize(("seed", "drones", "spares", "swap_s"), [
    (2, 2, 1, 60.0), (5, 2, 2, 30.0),
    (3, 3, 1, 120.0),  # full batteries (laps 5, 11, 6 of 600 s): some take-offs cannot move
])
def test_planned_takeoffs_keep_clear_of_landings(seed: int, drones: int, spares: int, swap_s: float) -> None:
    smap = random_patrol_map(seed, rows=20, cols=20, n_targets=9, n_blocks=3, max_block=4, objective="patrol",
                             weighted=True)
    spec = FleetSpec(drones=drones, endurance_s=600.0, swap_s=swap_s, spares=spares)
    plan = plan_fleet(smap, spec, seed=seed, speed_m_s=5.0, hold_s=5.0, method="learner")
    top_m = spec.altitude_m(spec.vehicles, smap.altitude_m)
    costs = FleetCosts.build(smap, plan.base, 5.0, 5.0, top_alt_m=top_m)
    by_slot = {s.slot: s.leave_index for s in plan.sorties}
    clear = [base_clear_s(costs, d.loop, by_slot[d.slot]) for d in plan.drones]
    assert all(c >= costs.descend_s + BASE_CLEAR_S for c in clear)
    for s, land, clear_s in _conflicts(plan.sorties, plan.schedule_period_s, clear, BASE_CLEAR_S):
        # kept only where taking off clear_s before that landing would outlast the battery, or come
        # before the vehicle has landed from its previous sortie and swapped its battery
        ready = max(o.land_s + r * plan.schedule_period_s for o in plan.sorties for r in range(-2, 3)
                    if o.sysid == s.sysid and o.land_s + r * plan.schedule_period_s <= s.takeoff_s)
        assert s.land_s - (land - clear_s) > spec.endurance_s or land - clear_s < ready + spec.swap_s, (s, land)
    assert all(s.duration_s <= spec.endurance_s for s in plan.sorties)
