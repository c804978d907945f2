"""End to end: plan the paper map, upload, fly on the emulator, measure visits and time lag."""

from __future__ import annotations

import json

import pytest

from mavsurv.flight.fly import FlightReport, fly, mission_acceptance_radius_m, mission_targets, write_flight_outputs
from mavsurv.flight.timelag import visit_order
from mavsurv.mission.builder import MissionOptions, build_mission
from mavsurv.planning.planner import plan


@pytest.fixture(scope="module")
def paper_route(paper_map):
    return plan(paper_map, method="exact").route


def _targets(smap):
    return {t.name: smap.grid.cell_to_latlon(t.cell) for t in smap.targets}


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_paper_map_every_target_visited_in_planned_order(paper_map, paper_route, autopilot: str) -> None:
    mission = build_mission(paper_route, MissionOptions(autopilot=autopilot))
    report = fly(mission, targets=_targets(paper_map), speedup=50)
    assert report.landed
    assert visit_order(report.targets) == list(paper_route.targets_visited) == ["gate", "yard", "tower"]
    for tv in report.targets.values():
        assert tv.visits == 1 and tv.max_revisit_s is None
    # every item that flies somewhere was reached (PX4: all; ArduPilot: all but its home slot)
    assert report.items_reached == len(mission.items) - (1 if autopilot == "ardupilot" else 0)
    # 13 moves of 20 m or 28.3 m, plus the way up and down: the track is at least the route length
    assert report.distance_m > 13 * 20
    # flight time is simulated seconds: at 5 m/s with 5 s holds at 3 targets it takes > 60 s
    assert report.flight_time_s > 60
    first = [report.targets[n].first_visit_s for n in ("gate", "yard", "tower")]
    assert first == sorted(first) and first[0] > 0


def test_patrol_loop_gives_revisits_and_time_lag(paper_map, paper_route, tmp_path) -> None:
    mission = build_mission(paper_route, MissionOptions(autopilot="ardupilot", loop=2))
    targets = _targets(paper_map)
    report = fly(mission, targets=targets, speedup=80)
    assert report.landed
    for name, tv in report.targets.items():
        assert tv.visits == 3, name
        assert tv.max_revisit_s is not None and tv.max_revisit_s > 30
    # the loop repeats the same legs: all three targets see about the same lag
    lags = [tv.max_revisit_s for tv in report.targets.values()]
    assert max(lags) - min(lags) < 5
    doc = report.to_json()
    assert set(doc) == {"flight_time_s", "distance_m", "items_reached", "targets", "photos_elsewhere"}
    assert set(doc["targets"]["gate"]) == {"first_visit_s", "visits", "max_revisit_s", "photos"}
    # the default camera is "roi": it points, it takes no photos
    assert {t["photos"] for t in doc["targets"].values()} == {0} and doc["photos_elsewhere"] == 0
    paths = write_flight_outputs(tmp_path, report, mission, targets)
    geo = json.loads(paths[0].read_text())
    line = geo["features"][0]["geometry"]
    assert line["type"] == "LineString" and len(line["coordinates"]) == len(report.track)
    assert paths[1].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper-6x6-flight.png", "paper-6x6-track.geojson"]


def test_targets_of_a_bare_mission(paper_route) -> None:
    mission = build_mission(paper_route, MissionOptions(autopilot="px4", hold_s=4.0))
    assert mission_targets(mission) == {
        name: (mission.items[s].lat_deg, mission.items[s].lon_deg) for name, s in mission.target_seqs.items()
    }
    from dataclasses import replace

    bare = replace(mission, target_seqs={})
    holding = mission_targets(bare)
    assert sorted(holding) == sorted(f"wp{s}" for s in mission.target_seqs.values())
    assert mission_acceptance_radius_m(mission) == pytest.approx(5.0)  # a quarter of the 20 m cell
    assert isinstance(FlightReport.__doc__, str)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_photo_camera_counts_one_photo_per_target_visit(paper_map, paper_route, autopilot: str) -> None:
    # PX4 gets IMAGE_START_CAPTURE items, ArduPilot DO_DIGICAM_CONTROL: both must end in CAMERA_IMAGE_CAPTURED.
    mission = build_mission(paper_route, MissionOptions(autopilot=autopilot, camera="photo", loop=1))
    report = fly(mission, targets=_targets(paper_map), speedup=80)
    assert report.landed
    assert report.photos == {"gate": 2, "yard": 2, "tower": 2}  # two passes, one photo on each arrival
    assert report.photos_elsewhere == 0
    assert report.to_json()["targets"]["yard"]["photos"] == 2
    assert "2 photos" in report.summary()
