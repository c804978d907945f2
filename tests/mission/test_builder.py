"""Route -> mission: item layout per autopilot, holds, speed, loops, simplify, dialect conversion."""

from __future__ import annotations

import math

import pytest

from mavsurv.errors import InputError
from mavsurv.mission.builder import MissionOptions, build_mission, convert_autopilot, simplify_cells
from mavsurv.mission.items import MavCmd, MavFrame, deg_to_e7


def _cmds(m):
    return [it.command for it in m.items]


def test_px4_layout_on_the_paper_route(paper_route):
    smap = paper_route.survey_map
    # The bare layout, without the payload items (tests/mission/test_payload.py covers those).
    m = build_mission(paper_route, MissionOptions(autopilot="px4", camera="none"))
    n = len(paper_route.cells)
    assert _cmds(m) == [MavCmd.NAV_TAKEOFF, MavCmd.DO_CHANGE_SPEED] + [MavCmd.NAV_WAYPOINT] * n + [MavCmd.NAV_LAND]
    take, speed, *wps, land = m.items
    lat0, lon0 = smap.grid.cell_to_latlon(smap.start)
    assert (take.x, take.y, take.z, take.frame) == (deg_to_e7(lat0), deg_to_e7(lon0), 30.0, MavFrame.GLOBAL_RELATIVE_ALT_INT)
    assert (speed.frame, speed.param1, speed.param2, speed.param3) == (MavFrame.MISSION, 1.0, 5.0, -1.0)
    for cell, wp in zip(paper_route.cells, wps, strict=True):
        lat, lon = smap.grid.cell_to_latlon(cell)
        assert (wp.x, wp.y, wp.z) == (deg_to_e7(lat), deg_to_e7(lon), 30.0)
        assert wp.param1 == (5.0 if cell in smap.target_cells else 0.0)
        assert wp.param2 == 5.0  # a quarter of the 20 m cell
        assert math.isnan(wp.param4)
    late, lone = smap.grid.cell_to_latlon(smap.end)
    assert (land.x, land.y, land.z) == (deg_to_e7(late), deg_to_e7(lone), 0.0)
    assert m.target_seqs == {"gate": 5, "yard": 7, "tower": 11}
    assert m.home_alt_m == 488.0 and (m.home_lat_deg, m.home_lon_deg) == (lat0, lon0)


def test_ardupilot_has_home_at_seq0_and_takeoff_at_seq1(paper_route):
    px4 = build_mission(paper_route, MissionOptions(autopilot="px4", loop=2))
    ap = build_mission(paper_route, MissionOptions(autopilot="ardupilot", loop=2))
    home, take = ap.items[0], ap.items[1]
    assert (home.command, home.frame, home.z) == (MavCmd.NAV_WAYPOINT, MavFrame.GLOBAL_INT, 488.0)
    assert take.command == MavCmd.NAV_TAKEOFF and take.seq == 1
    assert len(ap.items) == len(px4.items) + 1
    jp = next(it for it in px4.items if it.command == MavCmd.DO_JUMP)
    ja = next(it for it in ap.items if it.command == MavCmd.DO_JUMP)
    assert jp.param1 == 2 and ja.param1 == 3  # the start-cell waypoint, counting ArduPilot's home slot
    assert px4.items[int(jp.param1)].x == ap.items[int(ja.param1)].x
    assert jp.param2 == ja.param2 == 2
    assert ap.target_seqs == {k: v + 1 for k, v in px4.target_seqs.items()}


def test_convert_autopilot_round_trips(missions):
    for label, m in missions:
        other = "px4" if m.autopilot == "ardupilot" else "ardupilot"
        if any(it.command == MavCmd.DO_JUMP and it.param2 < 0 for it in m.items):
            with pytest.raises(InputError):
                convert_autopilot(m, other)
            continue
        back = convert_autopilot(convert_autopilot(m, other), m.autopilot)
        assert back.items == m.items, label
        assert back.fence == m.fence


def test_options_change_the_items(paper_route):
    m = build_mission(paper_route, MissionOptions(hold_s=9.0, cell_hold_s=1.5, acceptance_radius_m=2.0,
                                                  speed_m_s=3.5, altitude_m=42.0, finish="rtl", fence=False))
    wps = [it for it in m.items if it.command == MavCmd.NAV_WAYPOINT]
    assert {it.param1 for it in wps} == {9.0, 1.5} and {it.param2 for it in wps} == {2.0}
    assert {it.z for it in wps} == {42.0}
    assert m.items[1].param2 == 3.5 and m.cruise_speed_m_s == 3.5
    assert m.items[-1].command == MavCmd.NAV_RETURN_TO_LAUNCH and m.items[-1].frame == MavFrame.MISSION
    assert m.fence == ()


def test_loop_forever(paper_route):
    ap = build_mission(paper_route, MissionOptions(autopilot="ardupilot", loop=-1))
    jump = next(it for it in ap.items if it.command == MavCmd.DO_JUMP)
    assert jump.param2 == -1.0
    with pytest.raises(InputError, match="PX4"):
        build_mission(paper_route, MissionOptions(autopilot="px4", loop=-1))
    with pytest.raises(InputError, match="forever"):
        convert_autopilot(ap, "px4")
    none = build_mission(paper_route, MissionOptions(loop=0))
    assert MavCmd.DO_JUMP not in _cmds(none)


def test_loop_refused_when_the_return_leg_crosses_no_fly(routes):
    with pytest.raises(InputError, match="no-fly cell \\[2, 3\\]"):
        build_mission(routes["rotated-nofly"], MissionOptions(loop=1))


def test_simplify_keeps_targets_start_end_and_corners(routes):
    for name, route in routes.items():
        smap = route.survey_map
        full = build_mission(route, MissionOptions(fence=False))
        simple = build_mission(route, MissionOptions(simplify=True, fence=False))
        cells_full = [smap.grid.latlon_to_cell(it.lat_deg, it.lon_deg) for it in full.items
                      if it.command == MavCmd.NAV_WAYPOINT]
        cells = [smap.grid.latlon_to_cell(it.lat_deg, it.lon_deg) for it in simple.items
                 if it.command == MavCmd.NAV_WAYPOINT]
        assert cells_full == list(route.cells)
        assert cells[0] == smap.start and cells[-1] == route.cells[-1], name
        assert set(smap.target_cells) <= set(cells), name
        # every dropped cell lies in the middle of a straight run between kept ones
        kept = simplify_cells(route.cells, frozenset(smap.target_cells))
        for a, b in zip(kept, kept[1:]):
            da = route.cells[b][0] - route.cells[a][0], route.cells[b][1] - route.cells[a][1]
            steps = b - a
            assert all(
                (route.cells[a + k][0] - route.cells[a][0], route.cells[a + k][1] - route.cells[a][1])
                == (da[0] * k // steps, da[1] * k // steps) for k in range(steps + 1)
            ), name


def test_simplify_example_on_paper_route(paper_route):
    kept = simplify_cells(paper_route.cells, frozenset(paper_route.survey_map.target_cells))
    # (0,2) (1,3) (2,4) is a straight diagonal: (1,3) goes; (2,4)->(2,5) turns; every target stays
    assert 1 not in kept and 2 in kept
    assert kept[0] == 0 and kept[-1] == len(paper_route.cells) - 1
    assert len(kept) == 12  # (1,3) and (1,1) sit in the middle of straight diagonal runs


@pytest.mark.parametrize(
    "kw",
    [{"hold_s": -1.0}, {"speed_m_s": 0.0}, {"acceptance_radius_m": math.nan}, {"finish": "crash"},
     {"loop": -2}, {"loop": True}, {"autopilot": "inav"}, {"fence_margin_m": -5.0}, {"altitude_m": 0.0}],
)
def test_bad_options_are_refused(kw):
    with pytest.raises(ValueError, match="not understood"):
        MissionOptions(**kw)
