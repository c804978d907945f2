"""Fleet measurement on synthetic tracks with known answers: merged revisits, sorties, separation."""

from __future__ import annotations

import math

import pymap3d
import pytest

from mavsurv.flight.fleet_measure import (
    fleet_revisits,
    merged_revisit,
    min_separation,
    steady_start_s,
    vehicle_sorties,
)

LAT0, LON0, ALT0 = 47.0, 8.0, 400.0


def smp(t: float, east_m: float, north_m: float, rel_alt_m: float) -> tuple[float, float, float, float, float]:
    lat, lon, _h = pymap3d.enu2geodetic(east_m, north_m, 0.0, LAT0, LON0, 0.0)
    return (t, float(lat), float(lon), ALT0 + rel_alt_m, rel_alt_m)


def sweep(t_s: float, phase_s: float) -> float:
    """East position of a vehicle sweeping -100 m .. +100 m at 10 m/s (period 40 s)."""
    u = (t_s + phase_s) % 40.0
    return -100.0 + 10.0 * u if u <= 20.0 else 100.0 - 10.0 * (u - 20.0)


def test_merged_revisit_intervals_and_open_tail() -> None:
    entries = {1: [0.0, 100.0, 200.0], 2: [50.0, 150.0]}
    r = merged_revisit(entries, 0.0, 250.0)
    assert (r.visits, r.intervals, r.max_interval_s, r.open_tail_s, r.worst_s) == (5, 4, 50.0, 50.0, 50.0)
    assert dict(r.by_sysid) == {1: 3, 2: 2}
    # the window cuts visits before from_s; an unwatched end counts as an open interval
    late = merged_revisit(entries, 60.0, 400.0)
    assert (late.visits, late.max_interval_s, late.open_tail_s, late.worst_s) == (3, 50.0, 200.0, 200.0)
    # one visit gives no interval: no worst revisit
    assert merged_revisit({1: [10.0]}, 0.0, 30.0).worst_s is None
    with pytest.raises(ValueError, match="window"):
        merged_revisit(entries, 10.0, 5.0)


def test_fleet_revisits_merge_two_vehicles_and_ignore_the_ground() -> None:
    # Vehicle 1 sweeps through the target at the origin every 20 s (entries at x = -2 m / +2 m:
    # t = 9.8, 29.8, 49.8, ...); vehicle 2 the same, 10 s later; both sampled at 1 Hz, so the
    # entries are interpolated between samples.  Vehicle 1 first sits on the target on the ground.
    t1 = [smp(-5.0, 0.0, 0.0, 0.0)] + [smp(float(t), sweep(t, 0.0), 0.0, 30.0) for t in range(201)]
    t2 = [smp(float(t), sweep(t, -10.0), 0.0, 35.0) for t in range(10, 201)]
    tracks = {1: t1, 2: t2}
    alone = fleet_revisits({1: t1}, {"T": (LAT0, LON0)}, 2.0, 0.0, 200.0)["T"]
    assert alone.visits == 10
    assert alone.max_interval_s == pytest.approx(20.0, abs=1e-3)
    both = fleet_revisits(tracks, {"T": (LAT0, LON0)}, 2.0, 0.0, 200.0)["T"]
    assert both.visits == 20  # 9.8, 19.8, ..., 199.8
    assert both.max_interval_s == pytest.approx(10.0, abs=1e-3)
    assert both.open_tail_s == pytest.approx(0.2, abs=1e-3)
    assert dict(both.by_sysid) == {1: 10, 2: 10}
    # measured over a later window, the tail after vehicle 2 stops counts
    cut = fleet_revisits({1: t1, 2: t2[:100]}, {"T": (LAT0, LON0)}, 2.0, 50.0, 200.0)["T"]
    assert cut.max_interval_s == pytest.approx(20.0, abs=1e-3)


def test_steady_start_is_the_end_of_the_last_sortie_of_the_period_before() -> None:
    # sorties (takeoff, land) over a 600 s period; the one landing at 900 s belongs to the
    # period before until 300 s
    assert steady_start_s([(0.0, 500.0), (400.0, 900.0)], 600.0) == 300.0
    assert steady_start_s([(0.0, 500.0)], 600.0, start_s=1000.0) == 1000.0
    with pytest.raises(ValueError):
        steady_start_s([], 0.0)


def test_vehicle_sorties_battery_at_landing_and_distance() -> None:
    track = [smp(0.0, 0.0, 0.0, 0.0), smp(1.0, 0.0, 0.0, 0.0), smp(2.0, 0.0, 0.0, 10.0),
             smp(12.0, 100.0, 0.0, 10.0), smp(22.0, 100.0, 100.0, 10.0), smp(23.0, 100.0, 100.0, 0.0),
             smp(50.0, 100.0, 100.0, 0.0), smp(51.0, 100.0, 100.0, 5.0), smp(60.0, 100.0, 160.0, 5.0)]
    battery = [(0.0, 100.0), (20.0, 61.0), (23.5, 60.0), (40.0, 60.0), (55.0, 59.0)]
    got = vehicle_sorties(track, battery)
    assert [(s.takeoff_s, s.land_s, s.battery_at_landing_pct) for s in got] == [(2.0, 23.0, 60.0), (51.0, None, None)]
    assert got[0].distance_m == pytest.approx(200.0, abs=0.01)
    assert got[1].distance_m == pytest.approx(60.0, abs=0.01)


def _crossing(delta_s: float, alt_a: float, alt_b: float) -> dict[int, list[tuple[float, float, float, float, float]]]:
    # A flies east along y = 0 from x = -100 m, B north along x = 0 from y = -100 m, delta_s later,
    # both at 10 m/s: the relative position is (u, -u + 10 delta) with u = 10 t - 100, so the
    # closest approach is 10 delta / sqrt(2) at t = 10 + delta / 2.  Irregular sample times that
    # miss the closest instant: the exact minimum comes from the interpolation, not the samples.
    a = [smp(t, -100.0 + 10.0 * t, 0.0, alt_a) for t in (0.0, 3.0, 7.0, 13.0, 19.0, 20.0)]
    b = [smp(t, 0.0, -100.0 + 10.0 * (t - delta_s), alt_b) for t in (0.0, 1.7, 6.1, 12.9, 14.3, 20.0)]
    return {1: a, 2: b}


def test_separation_exact_between_samples() -> None:
    sep = min_separation(_crossing(2.0, 30.0, 30.0), layer_m=5.0)
    assert sep.min_horizontal_m == pytest.approx(20.0 / math.sqrt(2.0), abs=1e-3)
    assert sep.min_vertical_m == pytest.approx(0.0, abs=1e-6)
    assert sep.min_horizontal_within_layer_m == pytest.approx(20.0 / math.sqrt(2.0), abs=1e-3)
    assert sep.closest_pair == (1, 2)
    assert sep.closest_at_s == pytest.approx(11.0, abs=1e-3)
    assert sep.together_s == pytest.approx(20.0)
    assert sep.separated  # 14.1 m >= 10 m horizontally


def test_separation_fails_when_close_in_both_directions_and_layers_save_it() -> None:
    close = min_separation(_crossing(1.0, 30.0, 33.0), layer_m=5.0)
    assert close.min_horizontal_within_layer_m == pytest.approx(10.0 / math.sqrt(2.0), abs=1e-3)
    assert close.min_vertical_m == pytest.approx(3.0, abs=1e-6)
    assert not close.separated
    layered = min_separation(_crossing(0.0, 30.0, 35.0), layer_m=5.0)
    assert layered.min_horizontal_m == pytest.approx(0.0, abs=1e-6)  # straight over each other
    assert layered.min_vertical_m == pytest.approx(5.0, abs=1e-6)
    assert layered.min_horizontal_within_layer_m is None
    assert layered.separated


def test_separation_while_one_climbs_through_the_others_layer() -> None:
    # A hovers at (0, 0) at 30 m; B hovers 4 m east and climbs from 20 m to 40 m over 0..20 s:
    # closer than 5 m vertically from t = 5.05 to 14.95 s (to the 1 cm tolerance), at 4 m horizontally.
    a = [smp(float(t), 0.0, 0.0, 30.0) for t in range(0, 21, 5)]
    b = [smp(0.0, 4.0, 0.0, 20.0), smp(20.0, 4.0, 0.0, 40.0)]
    sep = min_separation({1: a, 2: b}, layer_m=5.0)
    assert sep.min_vertical_m == pytest.approx(0.0, abs=1e-6)
    assert sep.min_horizontal_within_layer_m == pytest.approx(4.0, abs=1e-3)
    assert 5.0 <= (sep.closest_at_s or 0.0) <= 15.0
    assert not sep.separated


def test_vehicles_on_the_ground_are_not_compared() -> None:
    ground = [smp(float(t), 0.0, 0.0, 0.0) for t in range(10)]
    sep = min_separation({1: ground, 2: list(ground), 3: [smp(0.0, 50.0, 0.0, 30.0), smp(9.0, 50.0, 0.0, 30.0)]},
                         layer_m=5.0)
    assert sep.together_s == 0.0
    assert sep.min_horizontal_m is None
    assert sep.separated
