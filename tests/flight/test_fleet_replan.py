"""The re-plan after losing a vehicle: the reduced fleet, planned by the fast split path.

The real-vehicle path (heartbeat loss, new missions uploaded, verified and started) is flown in
tests/flight/test_fleet_watch_cli.py and tests/flight/test_fleet_schedule_live.py.
"""

from __future__ import annotations

import pytest
from fleet_hand import hand_plan

from mavsurv.errors import InputError
from mavsurv.flight.fleet_replan import one_vehicle_fewer, replanner


def test_a_lost_vehicle_takes_a_spare_first_then_a_drone() -> None:
    smap, plan = hand_plan()
    replan = replanner(smap, speed_m_s=plan.speed_m_s, hold_s=plan.hold_s)
    spec = one_vehicle_fewer(plan.spec)
    assert (spec.drones, spec.spares) == (2, 0)  # the spare is gone, not a loop
    new = replan(spec)
    assert new.solver == "split" and (new.spec.drones, new.spec.spares) == (2, 0)
    assert sorted(t for d in new.drones for t in d.targets) == sorted(t.name for t in smap.targets)
    assert all(s.land_s - s.takeoff_s <= spec.endurance_s + 1e-6 for s in new.sorties)
    assert (one_vehicle_fewer(spec).drones, one_vehicle_fewer(spec).spares) == (1, 0)
    with pytest.raises(InputError, match="cannot lose it"):
        one_vehicle_fewer(one_vehicle_fewer(spec))
