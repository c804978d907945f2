"""Re-plan on heartbeat loss for a real fleet: an emulated fleet on one port, one vehicle falls silent."""

from __future__ import annotations

import math
import queue

from fleet_hand import hand_plan

from mavsurv.emulator.fleet import EmulatedFleet
from mavsurv.flight.fleet_replan import LossReplanner, ReplanResult, replanner, upload_replanned
from mavsurv.link.address import parse_url
from mavsurv.mission.fleet_missions import fleet_missions


def test_a_silent_vehicle_is_replanned_and_the_others_get_the_new_missions() -> None:
    smap, plan = hand_plan()
    got: queue.Queue[ReplanResult] = queue.Queue()
    replan = replanner(smap, speed_m_s=plan.speed_m_s, hold_s=plan.hold_s)
    with EmulatedFleet(3, speedup=1.0) as fleet:
        with LossReplanner(parse_url(f"udpout:{fleet.addresses[0]}"), plan, replan, got.put, timeout_s=2.0) as lr:
            # vehicle 2 goes silent, as in a reboot that never ends (the emulator's own silence)
            fleet.vehicle(2).muted_until_s = math.inf
            res = got.get(timeout=120.0)
            assert lr.errors == []
        assert res.lost == 2 and res.silent_s > 2.0
        assert (res.plan.spec.drones, res.plan.spec.spares) == (2, 0)  # the spare is gone, not a loop
        assert res.plan.solver == "split"
        assert res.sysid_of == {1: 1, 2: 3}
        assert got.empty()  # one loss, one re-plan
        errors = upload_replanned(res, smap, fleet.address_of)
        assert errors == {1: None, 3: None}
        expected = fleet_missions(res.plan, smap)
        first = {s.sysid: i for i, s in reversed(list(enumerate(res.plan.sorties)))}
        for new, old in res.sysid_of.items():
            held = fleet.mission(old)
            assert len(held) == len(expected[first[new]].mission.items)
        assert fleet.mission(2) == ()
