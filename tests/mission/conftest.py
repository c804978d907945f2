"""Fixtures for the mission tests: maps, routes, built missions, a MAVLink peer for MAVSDK."""

from __future__ import annotations

import itertools
from collections import deque
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
DATA = HERE / "data"
ROOT = HERE.parents[1]
MAP_PATHS = sorted((ROOT / "missions").glob("*.yaml")) + sorted(DATA.glob("*.yaml"))


def king_path(smap, a, b):
    """A shortest legal king-move path a -> b (BFS), both ends included."""
    from mavsurv.survey.grid import move_allowed

    prev = {a: None}
    queue = deque([a])
    while queue:
        cur = queue.popleft()
        if cur == b:
            break
        for dr, dc in itertools.product((-1, 0, 1), repeat=2):
            nxt = (cur[0] + dr, cur[1] + dc)
            if (dr or dc) and nxt not in prev and move_allowed(smap.grid, smap.no_fly, cur, (dr, dc)):
                prev[nxt] = cur
                queue.append(nxt)
    path = [b]
    while path[-1] != a:
        path.append(prev[path[-1]])
    return path[::-1]


def tour_route(smap):
    """A planner-free route: start -> every target in file order -> end, by shortest king paths."""
    from mavsurv.planning.route import Route

    stops = [smap.start, *smap.target_cells, smap.end]
    cells = [smap.start]
    for a, b in itertools.pairwise(stops):
        cells += king_path(smap, a, b)[1:]
    return Route(survey_map=smap, cells=tuple(cells), method="tour")


@pytest.fixture(scope="session")
def maps():
    """Every bundled map plus the test maps, by name."""
    from mavsurv.survey.survey_map import SurveyMap

    return {p.stem: SurveyMap.from_yaml(p) for p in MAP_PATHS}


@pytest.fixture(scope="session")
def routes(maps):
    """A route per map: the exact optimum for the paper map, a target tour for the others."""
    from mavsurv.planning.mdp import PatrolMDP, optimum
    from mavsurv.planning.route import Route

    out = {}
    for name, smap in maps.items():
        if name == "paper-6x6":
            sol = optimum(PatrolMDP.from_map(smap))
            out[name] = Route(survey_map=smap, cells=sol.cells, method="exact", reward=sol.reward)
        else:
            out[name] = tour_route(smap)
    return out


@pytest.fixture(scope="session")
def paper_route(routes):
    return routes["paper-6x6"]


@pytest.fixture(scope="session")
def option_sets():
    """Builder options exercised by the round-trip and interop tests (both autopilots)."""
    from mavsurv.mission.builder import MissionOptions

    sets = []
    for ap in ("px4", "ardupilot"):
        sets += [
            MissionOptions(autopilot=ap),
            MissionOptions(autopilot=ap, loop=3, simplify=True),
            MissionOptions(autopilot=ap, loop=1, finish="rtl", fence=False, hold_s=12.5, speed_m_s=7.25),
            # The payload options: every camera mode, both gimbal commands, the altitude frames.
            MissionOptions(autopilot=ap, camera="photo", gimbal_pitch_deg=-30.0, altitude_frame="amsl"),
            MissionOptions(autopilot=ap, camera="video", gimbal_pitch_deg=-45.5, gimbal_command="mount", loop=2),
        ]
    sets.append(MissionOptions(autopilot="ardupilot", camera="none", altitude_frame="terrain", finish="rtl"))
    sets.append(MissionOptions(autopilot="ardupilot", loop=-1, simplify=True, fence_margin_m=3.3))
    return sets


@pytest.fixture(scope="session")
def missions(routes, option_sets):
    """(label, Mission) for every map x option set (loop/RTL legs skipped where the straight leg is unsafe)."""
    from mavsurv.errors import InputError
    from mavsurv.mission.builder import build_mission

    out = []
    for name, route in routes.items():
        for k, opts in enumerate(option_sets):
            try:
                out.append((f"{name}-{opts.autopilot}-{k}", build_mission(route, opts)))
            except InputError as exc:
                # only a straight loop or return-to-launch leg through a no-fly margin may refuse
                assert opts.loop or opts.finish == "rtl", exc
    return out
