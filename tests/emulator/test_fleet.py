"""A fleet on the emulator over loopback with pymavlink: one port (a mesh radio) or a port each,
one simulated clock, a battery per vehicle, a simulated failure, a per-vehicle fault."""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import pytest

from mavsurv.emulator.fault_modes import FaultModes
from mavsurv.emulator.fleet import EmulatedFleet
from mavsurv.mission.items import MavMissionResult

from .conftest import CMD_ARM, HOME, FleetGcs, square_items

pytestmark = pytest.mark.timeout(120)

CMD_REQUEST_MESSAGE = 512
MSG_AUTOPILOT_VERSION = 148


@pytest.fixture
def fleet() -> Iterator[Any]:
    made: list[EmulatedFleet] = []

    def make(n: int, **kw: Any) -> EmulatedFleet:
        kw.setdefault("home", HOME)
        f = EmulatedFleet(n, **kw)
        f.start()
        made.append(f)
        return f

    yield make
    for f in made:
        f.stop()


def _sources(conn: Any, n_msgs: int, mtype: str) -> set[int]:
    seen: set[int] = set()
    for _ in range(n_msgs):
        m = conn.recv_match(type=mtype, blocking=True, timeout=1.0)
        if m is not None:
            seen.add(m.get_srcSystem())
    return seen


def test_three_vehicles_on_one_port_answer_only_their_own_target_system(fleet):
    f = fleet(3, speedup=5.0)
    assert len(f.addresses) == 1 and f.sysids == (1, 2, 3)
    g2 = FleetGcs(f.addresses[0], target=2)
    g2.heartbeat()
    assert _sources(g2.conn, 30, "HEARTBEAT") == {1, 2, 3}  # the whole fleet on one link
    items = square_items("px4")
    assert g2.upload(items) == MavMissionResult.MAV_MISSION_ACCEPTED
    assert [it.seq for it in f.mission(2)] == [it.seq for it in items]
    assert f.mission(1) == () and f.mission(3) == ()  # only vehicle 2 holds it
    g3 = FleetGcs(f.addresses[0], target=3)
    assert g3.command(CMD_ARM, 1.0) == 0
    assert f.snapshot(3).armed and not f.snapshot(1).armed and not f.snapshot(2).armed
    # target_system 0 is a broadcast: every vehicle answers
    g2.drain()
    g2.mav.command_long_send(0, 0, CMD_REQUEST_MESSAGE, 0, MSG_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)
    assert _sources(g2.conn, 6, "AUTOPILOT_VERSION") == {1, 2, 3}


def test_each_vehicle_keeps_its_own_sequence_numbers(fleet):
    f = fleet(2, speedup=5.0)
    g = FleetGcs(f.addresses[0], target=1)
    seqs: dict[int, list[int]] = {1: [], 2: []}
    while min(len(v) for v in seqs.values()) < 20:
        m = g.conn.recv_match(blocking=True, timeout=2.0)
        assert m is not None
        if m.get_srcSystem() in seqs:
            seqs[m.get_srcSystem()].append(m.get_seq())
    for s in seqs.values():  # each its own counter, +1 per message (mod 256)
        assert all((b - a) % 256 == 1 for a, b in zip(s, s[1:], strict=False))


def test_port_per_vehicle_gives_three_ports_each_with_its_own_vehicle(fleet):
    f = fleet(3, port_per_vehicle=True, speedup=5.0)
    assert len(f.addresses) == 3 and len({a.rsplit(":", 1)[1] for a in f.addresses}) == 3
    for sysid, address in zip((1, 2, 3), f.addresses, strict=True):
        g = FleetGcs(address, target=sysid)
        assert _sources(g.conn, 8, "HEARTBEAT") == {sysid}
        g.close()
    g3 = FleetGcs(f.addresses[2], target=3)
    assert g3.upload(square_items("px4")) == MavMissionResult.MAV_MISSION_ACCEPTED
    assert len(f.mission(3)) == 6 and f.mission(1) == () and f.mission(2) == ()


def test_port_per_vehicle_with_a_fixed_port_counts_up_from_it():
    from mavsurv.emulator.sockets import bind_udp

    probe = bind_udp("127.0.0.1", 0)
    base = int(probe.getsockname()[1])
    probe.close()
    with EmulatedFleet(2, port_per_vehicle=True, port=base, home=HOME) as f:
        assert f.addresses == (f"127.0.0.1:{base}", f"127.0.0.1:{base + 1}")


def test_one_shared_clock_every_vehicle_at_the_same_simulated_time(fleet):
    f = fleet(3, speedup=50.0)
    f.wait_until(1, lambda s: s.sim_time_s > 5.0, timeout_s=30)
    snaps = f.snapshots()
    assert len({s.sim_time_s for s in snaps.values()}) == 1
    assert snaps[1].sim_time_s > 5.0


def test_the_speedup_ceiling_holds_for_the_fleets_total_position_stream():
    assert EmulatedFleet(3, speedup=1000.0).effective_speedup == pytest.approx(1000.0 / 5.0 / 3)
    assert EmulatedFleet(3, speedup=1000.0, position_hz=1.0).effective_speedup == pytest.approx(1000.0 / 3)
    assert EmulatedFleet(3, speedup=50.0).effective_speedup == 50.0


def test_the_battery_drains_in_flight_and_both_status_messages_report_it(fleet):
    f = fleet(2, speedup=20.0, endurance_s=400.0)
    g = FleetGcs(f.addresses[0], target=1)
    g.takeoff(10.0)
    f.wait_until(1, lambda s: s.rel_alt_m > 9.0 and s.battery_pct is not None and s.battery_pct <= 95, timeout_s=60)
    bs = g.recv("BATTERY_STATUS", timeout_s=5.0, cond=lambda m: m.battery_remaining <= 95)
    ss = g.recv("SYS_STATUS", timeout_s=5.0, cond=lambda m: m.battery_remaining <= 95)
    assert bs is not None and ss is not None
    assert 0 < bs.battery_remaining < 100 and bs.current_battery > 0 and bs.time_remaining < 400
    assert bs.voltages[0] < 4200 and bs.voltages[4] == 65535  # a 4S pack, volts per cell falling
    assert 10000 < ss.voltage_battery < 16800 and ss.current_battery > 0
    parked = f.snapshot(2)  # on the ground, disarmed: nothing drawn
    assert parked.battery_pct == 100 and not parked.armed


def test_an_empty_battery_returns_lands_and_a_swap_fills_it(fleet):
    f = fleet(1, port_per_vehicle=True, speedup=20.0, endurance_s=60.0, swap_s=10.0)
    g = FleetGcs(f.addresses[0], target=1)
    g.takeoff(10.0)
    texts = g.texts(timeout_s=30.0, until="executing RTL")
    assert "Low battery level! Return advised" in texts and "Critical battery level!, executing RTL" in texts
    assert f.snapshot(1).mode == "RTL"
    down = f.wait_until(1, lambda s: s.landed and not s.armed, timeout_s=60)
    assert down.battery_pct is not None and down.battery_pct <= 7
    assert "Battery swapped" in g.texts(timeout_s=30.0, until="Battery swapped")
    full = f.snapshot(1)
    assert full.battery_pct == 100 and full.battery_swaps == 1


def test_the_land_failsafe_lands_where_it_is(fleet):
    f = fleet(1, speedup=20.0, endurance_s=40.0, battery_action="land")
    g = FleetGcs(f.addresses[0], target=1)
    g.takeoff(10.0)
    assert "Critical battery level!, landing" in g.texts(timeout_s=30.0, until="Critical battery level!")
    assert f.snapshot(1).mode == "LAND"
    f.wait_until(1, lambda s: s.landed and not s.armed, timeout_s=60)


def test_ardupilot_says_it_as_ardupilot_does(fleet):
    f = fleet(1, speedup=20.0, endurance_s=40.0, autopilot="ardupilot")
    g = FleetGcs(f.addresses[0], target=1)
    assert g.command(176, 1, 4) == 0  # DO_SET_MODE GUIDED
    g.takeoff(10.0)
    texts = g.texts(timeout_s=30.0, until="is critical")
    assert any(t.startswith("Battery 1 is low ") and t.endswith(" mAh") for t in texts), texts
    assert f.snapshot(1).mode == "RTL"


def test_fail_lands_that_vehicle_at_the_simulated_time_and_it_stays_down(fleet):
    f = fleet(2, speedup=20.0)
    g1, g2 = FleetGcs(f.addresses[0], target=1), FleetGcs(f.addresses[0], target=2)
    g1.takeoff(10.0)
    g2.takeoff(10.0)
    f.wait_until(2, lambda s: s.rel_alt_m > 9.0, timeout_s=60)
    at_s = f.sim_time_s() + 5.0
    f.fail(2, at_s)
    assert "Simulated failure: landing" in g2.texts(timeout_s=30.0, until="Simulated failure")
    assert f.sim_time_s() >= at_s
    down = f.wait_until(2, lambda s: s.landed and not s.armed, timeout_s=60)
    assert down.failed
    flying = f.snapshot(1)
    assert flying.armed and flying.rel_alt_m > 9.0 and not flying.failed
    assert g2.command(CMD_ARM, 1.0) == 0  # it takes the command, and comes straight down again
    f.wait_until(2, lambda s: not s.armed, timeout_s=30)


def test_one_vehicle_of_the_fleet_nacks_uploads_the_others_accept(fleet):
    f = fleet(3, speedup=5.0, faults={2: FaultModes(nack_at=0)})
    items = square_items("px4")
    results = {k: FleetGcs(f.addresses[0], target=k).upload(items) for k in (1, 2, 3)}
    assert results[1] == results[3] == MavMissionResult.MAV_MISSION_ACCEPTED
    assert results[2] != MavMissionResult.MAV_MISSION_ACCEPTED and f.mission(2) == ()


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        ({"n_vehicles": 0}, "n_vehicles"),
        ({"n_vehicles": 2, "sysid": 3}, "sysid"),
        ({"n_vehicles": 2, "faults": {3: FaultModes(nack_at=0)}}, "sysid 3"),
        ({"n_vehicles": 2, "faults": {1: FaultModes(reboot_at=0)}}, "reboot_at"),
        ({"n_vehicles": 2, "home": [HOME]}, "homes"),
        ({"n_vehicles": 2, "endurance_s": 0.0}, "endurance_s"),
        ({"n_vehicles": 2, "battery_action": "pray"}, "action"),
        ({"n_vehicles": 2, "position_hz": 0.0}, "position_hz"),
    ],
)
def test_bad_fleet_arguments_are_refused_naming_them(kw, needle):
    with pytest.raises(ValueError, match=needle):
        EmulatedFleet(**kw)


@pytest.mark.parametrize("port_per_vehicle", [False, True])
def test_three_vehicles_fly_their_own_missions_at_once(fleet, port_per_vehicle):
    f = fleet(3, port_per_vehicle=port_per_vehicle, speedup=20.0, endurance_s=1200.0)
    gs = {k: FleetGcs(f.address_of(k), target=k) for k in f.sysids}
    for k, g in gs.items():
        assert g.upload(square_items("px4", side_m=20.0 * k, alt_m=10.0 + 5 * k)) == 0
    for g in gs.values():
        assert g.command(300, 0, 0) == 0  # MISSION_START (PX4 arms on it)
    peak = dict.fromkeys(gs, 0.0)
    deadline = time.monotonic() + 90.0
    while True:
        snaps = f.snapshots()
        for k, s in snaps.items():
            peak[k] = max(peak[k], s.rel_alt_m)
        if all(s.mission_finished and not s.armed for s in snaps.values()):
            break
        assert time.monotonic() < deadline, snaps
        time.sleep(0.02)
    assert [round(peak[k]) for k in (1, 2, 3)] == [15, 20, 25]  # each flew its own mission
    for k in gs:
        s = f.snapshot(k)
        assert s.landed and s.battery_pct is not None and 90 < s.battery_pct < 100
