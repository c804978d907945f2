"""Flight figures do not depend on the speed-up; too sparse a track is an error, not zero visits."""

from __future__ import annotations

import pytest

from mavsurv.errors import LinkError
from mavsurv.flight.fly import check_sampling, flight_window, fly
from mavsurv.mission.builder import MissionOptions, build_mission
from mavsurv.planning.planner import plan


@pytest.fixture(scope="module")
def paper_flights(paper_map):
    """The paper map's exact plan flown at 50x and at 1000x requested (the emulator runs that at 200x)."""
    route = plan(paper_map, method="exact").route
    mission = build_mission(route, MissionOptions(autopilot="px4"))
    targets = {t.name: paper_map.grid.cell_to_latlon(t.cell) for t in paper_map.targets}
    return {s: fly(mission, targets=targets, speedup=s) for s in (50.0, 1000.0)}


def test_paper_map_figures_agree_between_speedups(paper_flights) -> None:
    slow, fast = paper_flights[50.0], paper_flights[1000.0]
    assert slow.landed and fast.landed
    assert abs(slow.flight_time_s - fast.flight_time_s) <= 1.0
    assert abs(slow.distance_m - fast.distance_m) <= 0.02 * slow.distance_m
    assert slow.items_reached == fast.items_reached
    assert set(slow.targets) == set(fast.targets) == {"gate", "yard", "tower"}
    for name, tv in slow.targets.items():
        other = fast.targets[name]
        assert tv.visits == other.visits == 1, name
        assert tv.first_visit_s is not None and other.first_visit_s is not None
        assert abs(tv.first_visit_s - other.first_visit_s) <= 1.0, name
    # the track is a 5 Hz simulated-time series at both speeds (a lost datagram at most here and there)
    for report in (slow, fast):
        gaps = [b[0] - a[0] for a, b in zip(report.track, report.track[1:], strict=False)]
        assert max(gaps) <= 0.45
        assert len(report.track) >= 0.9 * report.flight_time_s * 5


def test_sparse_position_samples_are_an_error(paper_flights) -> None:
    track = paper_flights[50.0].track
    samples = [(*p, 0.0) for p in track]
    check_sampling(samples, 5.0)  # the real 5 Hz track passes
    # what a real-time cap of 25 Hz did at 500x: one sample per 10 s of simulated time
    sparse = samples[::50]
    with pytest.raises(LinkError, match="too sparse to measure visits"):
        check_sampling(sparse, 5.0)
    # the speed reported at a sample counts even when the chord is short (a pass out and back)
    with pytest.raises(LinkError, match="acceptance radius"):
        check_sampling([(0.0, 47.0, 8.0, 30.0, 5.0), (2.0, 47.0, 8.0, 30.0, 5.0)], 5.0)


def test_flight_window_cuts_parked_time_at_both_ends() -> None:
    ground = [(t, 47.0, 8.0, 0.0, 0.0) for t in (0.0, 0.2, 0.4)]
    air = [(0.6, 47.0, 8.0, 0.5, 0.0), (0.8, 47.0, 8.0, 1.0, 0.0), (1.0, 47.0, 8.00001, 0.2, 1.0)]
    parked = [(t, 47.0, 8.00001, 0.0, 0.0) for t in (1.2, 1.4, 1.6, 99.0)]
    window = flight_window([*parked, *air, *ground, air[0]], landed=True)  # out of order, one repeat
    assert [s[0] for s in window] == [0.4, 0.6, 0.8, 1.0, 1.2]
    assert flight_window(ground, landed=True) == []
    assert [s[0] for s in flight_window([*ground, *air], landed=False)] == [0.4, 0.6, 0.8, 1.0]
