"""``upload --start-at nearest``: a re-planned loop replaces the mission of a vehicle in flight (real emulator).

The emulator follows PX4's and ArduPilot's source here (``mavsurv/emulator/mission_replace.py``): a
mission replaced in flight keeps flying, and MISSION_SET_CURRENT then picks the item.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.link import LinkParams, VehicleLink
from mavsurv.mission import formats
from mavsurv.mission.builder import MissionOptions
from mavsurv.mission.nearest import nearest_waypoint
from mavsurv.mission.planned import plan_mission
from mavsurv.planning.patrol.replan import replan_loop
from mavsurv.planning.patrol.warm import WarmStart, _split_legs
from mavsurv.survey.survey_map import SurveyMap

ROOT = Path(__file__).resolve().parents[2]
HARBOUR = ROOT / "missions" / "harbour-patrol-12x12.yaml"


def _maps() -> tuple[SurveyMap, SurveyMap]:
    old = SurveyMap.from_yaml(HARBOUR, objective="tour")
    data = old.to_dict()
    data["targets"].append({"name": "slipway", "cell": [9, 5]})
    return old, SurveyMap.from_dict(data)


def _missions(autopilot: str):
    """The old tour's mission and the re-planned one (a target added), in ``autopilot``'s numbering."""
    old_map, new_map = _maps()
    opts = MissionOptions(autopilot=autopilot)
    old = plan_mission(old_map, options=opts)
    lp = old.loop
    names = [t.name for t in old_map.targets]
    visits = tuple(names[i] for i in lp.visits)
    warm = WarmStart(path="old", old_map=old_map, objective="tour", visits=visits,
                     legs=_split_legs(old_map, lp.loop, visits))
    new_lp = replan_loop(new_map, warm, speed_m_s=opts.speed_m_s, hold_s=opts.hold_s)
    new = plan_mission(new_map, options=opts, warm=warm)
    assert new.loop is not None and new.loop.value == pytest.approx(new_lp.value)
    return old.mission(), new.mission()


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_upload_start_at_nearest_flies_on_from_the_nearest_item(autopilot, tmp_path):
    from mavsurv.emulator import Emulator

    old, new = _missions(autopilot)
    path = tmp_path / "new.plan"
    formats.write(path, new)
    home = (old.home_lat_deg, old.home_lon_deg, old.home_alt_m)
    with Emulator(autopilot=autopilot, speedup=10, home=home) as emu:
        with VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10.0, params=LinkParams()) as link:
            link.upload(old)
            link.start(arm_timeout_s=30.0)
        half = len(old.items) // 2
        emu.wait_until(lambda s: s.armed and s.rel_alt_m > 5.0 and s.current_seq >= half, timeout_s=120.0)
        res = CliRunner().invoke(main, ["upload", str(path), "--udp", emu.address, "-q", "--start-at", "nearest"],
                                 catch_exceptions=False)
        assert res.exit_code == 0, res.stderr
        m = re.search(r"flying on from item (\d+), the waypoint nearest to the vehicle \((\d+) m\)", res.stdout)
        assert m is not None, res.stdout
        seq, dist_m = int(m.group(1)), int(m.group(2))
        now = emu.snapshot()
        # the vehicle holds the new mission (as on the wire), flies it from that item, in the air
        held = emu.mission(0)
        assert len(held) == len(new.items) != len(old.items)
        assert [(it.command, it.x, it.y) for it in held[1:]] == [(it.command, it.x, it.y) for it in new.items[1:]]
        # at 10x the vehicle may already have reached that item (it is the nearest one) and moved on to the next
        assert now.current_seq == seq or (now.current_seq == seq + 1 and seq in now.reached_seqs), now
        assert now.armed and not now.landed
        assert new.items[seq].command == 16 and seq > 1  # a loop waypoint: not the takeoff, not item 0
        # the vehicle was somewhere on the old loop: never farther from the chosen waypoint than any point
        # of the old route is from its nearest new waypoint (the exact choice: the hovering test below)
        assert dist_m <= _farthest_from_new(old, new) + 1.0
        # it flies on: reaches that item and the next ones without landing or going back to the start
        lowest = emu.wait_until(lambda s: seq + 2 in s.reached_seqs or s.landed, timeout_s=120.0)
        assert not lowest.landed and lowest.armed
        assert min(lowest.reached_seqs) >= seq, lowest.reached_seqs
        assert lowest.rel_alt_m > 5.0


def _farthest_from_new(old, new) -> float:
    """The largest distance from a point of the old route (its waypoints' legs) to the new mission's nearest waypoint."""
    pts = [it for it in old.items if it.command == 16 and it.has_position]
    worst = 0.0
    for a, b in zip(pts, pts[1:], strict=False):
        for f in (i / 10 for i in range(11)):
            lat, lon = a.lat_deg + (b.lat_deg - a.lat_deg) * f, a.lon_deg + (b.lon_deg - a.lon_deg) * f
            worst = max(worst, nearest_waypoint(new, lat, lon).distance_m)
    return worst


def test_a_hovering_vehicle_gets_exactly_the_nearest_item_and_resumes_there(tmp_path):
    from mavsurv.emulator import Emulator
    from mavsurv.link.vehicle_commands import pause, resume

    old, new = _missions("px4")
    path = tmp_path / "new.plan"
    formats.write(path, new)
    with Emulator(autopilot="px4", speedup=10, home=(old.home_lat_deg, old.home_lon_deg, old.home_alt_m)) as emu:
        with VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10.0, params=LinkParams()) as link:
            link.upload(old)
            link.start(arm_timeout_s=30.0)
            emu.wait_until(lambda s: s.armed and s.rel_alt_m > 5.0 and s.current_seq >= len(old.items) // 3,
                           timeout_s=120.0)
            pause(link)
        here = emu.wait_until(lambda s: s.mode == "LOITER" and s.ground_speed_m_s < 0.01, timeout_s=60.0)
        want = nearest_waypoint(new, here.lat_deg, here.lon_deg)
        res = CliRunner().invoke(main, ["upload", str(path), "--udp", emu.address, "-q", "--start-at", "nearest"],
                                 catch_exceptions=False)
        assert res.exit_code == 0, res.stderr
        m = re.search(r"flying on from item (\d+), the waypoint nearest to the vehicle \((\d+) m\)", res.stdout)
        assert m is not None, res.stdout
        assert int(m.group(1)) == want.seq  # from GLOBAL_POSITION_INT (degE7): the same to a centimetre
        assert abs(int(m.group(2)) - want.distance_m) <= 1.0
        assert emu.snapshot().current_seq == want.seq
        with VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10.0, params=LinkParams()) as link:
            resume(link)
        done = emu.wait_until(lambda s: want.seq in s.reached_seqs or s.landed, timeout_s=120.0)
        assert not done.landed and min(done.reached_seqs) == want.seq


def test_nearest_waypoint_is_the_closest_nav_waypoint() -> None:
    _, new = _missions("px4")
    wps = [it for it in new.items if it.command == 16]
    target = wps[len(wps) // 2]
    got = nearest_waypoint(new, target.lat_deg + 1e-6, target.lon_deg)
    assert new.items[got.seq].x == target.x and new.items[got.seq].y == target.y
    assert got.distance_m == pytest.approx(0.111, abs=0.01)


def test_start_at_nearest_refuses_a_vehicle_on_the_ground(tmp_path):
    from mavsurv.emulator import Emulator

    _, new = _missions("px4")
    path = tmp_path / "new.plan"
    formats.write(path, new)
    with Emulator(autopilot="px4", home=(new.home_lat_deg, new.home_lon_deg, new.home_alt_m)) as emu:
        res = CliRunner().invoke(main, ["upload", str(path), "--udp", emu.address, "-q", "--start-at", "nearest"],
                                 catch_exceptions=False)
        assert res.exit_code == 1
        assert res.stderr.strip().splitlines() == [
            "mavsurv: error: --start-at nearest replaces a mission in flight; the vehicle is not flying "
            "(nothing uploaded; upload without --start-at, or with --start)"]
        assert emu.mission(0) == ()
