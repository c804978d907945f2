"""Route smoothing: same reward events, fewer metres and turns."""

from __future__ import annotations

import json
import math
from itertools import pairwise
from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.planning.mdp import PatrolMDP, RewardParams
from mavsurv.planning.planner import default_params, plan
from mavsurv.planning.smoothing import (
    cells_to_actions,
    count_turns,
    dedupe_stays,
    length_cells,
    smooth_cells,
    timed_cells,
)
from mavsurv.survey.random_maps import random_map
from mavsurv.survey.survey_map import SurveyMap

Cell = tuple[int, int]
MISSIONS = Path(__file__).resolve().parents[2] / "missions"
METHODS = ("improved", "paper", "exact")


def _map(rows: int, cols: int, start: Cell, end: Cell, targets: list[Cell], no_fly: tuple[Cell, ...] = (),
         horizon: int = 30) -> SurveyMap:
    return SurveyMap.from_dict({
        "name": "hand", "origin": {"lat_deg": 47.4, "lon_deg": 8.5}, "cell_size_m": 10,
        "rows": rows, "cols": cols, "altitude_m": 20, "start": list(start), "end": list(end),
        "targets": [{"name": f"T{i}", "cell": list(c)} for i, c in enumerate(targets)],
        "no_fly": [list(c) for c in no_fly], "horizon": horizon,
    })


def _events(m: SurveyMap, cells: tuple[Cell, ...]) -> list[tuple[int, Cell]]:
    """(action index, cell) of every first target visit and of the end."""
    seen: set[Cell] = set()
    out = []
    for k, c in enumerate(cells):
        if (c in m.target_cells and c not in seen) or c == m.end:
            out.append((k, c))
            seen.add(c)
    return out


def _reward(m: SurveyMap, cells: tuple[Cell, ...], invalid_move: str = "end") -> float:
    mdp = PatrolMDP.from_map(m, RewardParams(invalid_move=invalid_move))
    return mdp.evaluate_actions(list(cells_to_actions(m, cells)))


def _all_maps(bundled: dict[str, SurveyMap]) -> list[SurveyMap]:
    rand = [random_map(s) for s in range(7000, 7012)]
    rand += [random_map(s, rows=10, cols=10, n_targets=5, max_no_fly=8, horizon=40) for s in range(7100, 7108)]
    return [*bundled.values(), *rand]


# -- hand-made segments ---------------------------------------------------------------
def test_zigzag_segment_becomes_straight() -> None:
    m = _map(3, 7, (1, 0), (1, 6), [(0, 3)])
    zigzag = ((1, 0), (2, 1), (1, 2), (2, 3), (1, 4), (2, 5), (1, 6))
    out = smooth_cells(m, zigzag)
    assert out == tuple((1, c) for c in range(7))
    assert length_cells(zigzag) == pytest.approx(6 * math.sqrt(2)) and length_cells(out) == 6.0
    assert count_turns(zigzag) == 5 and count_turns(out) == 0
    assert _reward(m, out) == _reward(m, zigzag)


def test_straight_route_is_left_alone() -> None:
    m = _map(3, 7, (1, 0), (1, 6), [(0, 3)])
    straight = tuple((1, c) for c in range(7))
    assert smooth_cells(m, straight) == straight


def test_no_fly_cells_and_unvisited_targets_are_never_entered() -> None:
    # The straight row 1 holds a no-fly cell at (1, 2) and target T1 at (1, 4),
    # which the route reaches only later, after T0 at (2, 6).
    m = _map(3, 8, (1, 0), (1, 7), [(2, 6), (1, 4)], no_fly=((1, 2),))
    route = ((1, 0), (0, 1), (0, 2), (0, 3), (0, 4), (1, 5), (2, 5), (2, 6),
             (2, 5), (1, 4), (1, 5), (1, 6), (1, 7))
    assert _events(m, route) == [(7, (2, 6)), (9, (1, 4)), (12, (1, 7))]
    out = smooth_cells(m, route)
    assert out != route and len(out) == len(route)
    assert not set(out) & m.no_fly
    assert (1, 4) not in out[:9]  # T1 first visited at the same index as before
    assert _events(m, out) == _events(m, route)
    assert length_cells(out) < length_cells(route)
    assert _reward(m, out) == _reward(m, route)


def test_end_cell_is_not_entered_early() -> None:
    # A 4-move segment to the target T0 could pass over the end cell at (1, 2).
    m = _map(3, 5, (1, 0), (1, 2), [(1, 4)])
    route = ((1, 0), (2, 1), (2, 2), (2, 3), (1, 4), (1, 3), (1, 2))
    out = smooth_cells(m, route)
    assert m.end not in out[:-1]
    assert _events(m, out) == _events(m, route)


def test_loiter_segment_keeps_its_move_count() -> None:
    # 6 moves to a target 2 cells away: the route must waste moves; it still does.
    m = _map(5, 5, (2, 0), (4, 4), [(2, 2)])
    route = ((2, 0), (3, 1), (4, 0), (3, 0), (4, 1), (3, 2), (2, 2), (3, 3), (4, 4))
    out = smooth_cells(m, route)
    assert len(out) == len(route) and out[6] == (2, 2) and out[-1] == (4, 4)
    assert length_cells(out) <= length_cells(route)
    assert all(max(abs(a[0] - b[0]), abs(a[1] - b[1])) == 1 for a, b in pairwise(out))


def test_stay_segments_are_untouched() -> None:
    # Start in the corner (0, 0): "left" (action 7) is blocked, a held step with "stay".
    m = _map(3, 6, (0, 0), (0, 5), [(2, 2)])
    actions = (7, 2, 2, 4, 2, 4, 5)  # stay, two moves to T0, then a zigzag to the end
    cells = timed_cells(m, actions, "stay")
    assert cells == ((0, 0), (0, 0), (1, 1), (2, 2), (1, 3), (2, 4), (1, 5), (0, 5))
    out = smooth_cells(m, cells)
    assert out[:4] == cells[:4]  # the segment holding the stay is kept
    assert out != cells and length_cells(out[3:]) < length_cells(cells[3:])
    assert _events(m, out) == _events(m, cells)
    assert _reward(m, out, "stay") == _reward(m, cells, "stay")
    assert length_cells(out) <= length_cells(cells)


def test_cells_actions_roundtrip(paper_map: SurveyMap) -> None:
    mdp = PatrolMDP.from_map(paper_map)
    exact_cells = plan(paper_map, method="exact", smooth=False).route.cells
    assert timed_cells(paper_map, cells_to_actions(paper_map, exact_cells)) == exact_cells
    assert dedupe_stays(((0, 0), (0, 0), (0, 1), (0, 1))) == ((0, 0), (0, 1))
    with pytest.raises(ValueError, match="king move"):
        cells_to_actions(paper_map, ((0, 2), (0, 4)))
    assert mdp.evaluate_actions(list(cells_to_actions(paper_map, exact_cells))) == pytest.approx(42.0)


# -- planned routes ---------------------------------------------------------------------
@pytest.mark.parametrize("method", METHODS)
def test_reward_unchanged_and_length_never_increases(bundled_maps: dict[str, SurveyMap], method: str) -> None:
    before = after = 0.0
    turns_before = turns_after = 0
    changed = 0
    for m in _all_maps(bundled_maps):
        raw = plan(m, method=method, seed=1, smooth=False).route
        smo = plan(m, method=method, seed=1).route
        assert smo.reward == raw.reward and smo.iterations == raw.iterations
        assert _reward(m, smo.cells) == _reward(m, raw.cells), m.name
        assert _reward(m, smo.cells) == pytest.approx(raw.reward, abs=1e-9), m.name
        # same targets at the same action indices, so every segment has its move count
        assert _events(m, smo.cells) == _events(m, raw.cells), m.name
        assert len(smo.cells) == len(raw.cells) and smo.targets_visited == raw.targets_visited
        assert not set(smo.cells) & m.no_fly
        assert length_cells(smo.cells) <= length_cells(raw.cells) + 1e-12, m.name
        before += length_cells(raw.cells)
        after += length_cells(smo.cells)
        turns_before += count_turns(raw.cells)
        turns_after += count_turns(smo.cells)
        changed += smo.cells != raw.cells
    assert changed >= 10 and after < 0.95 * before and turns_after < turns_before


def test_plan_with_stay_moves_keeps_its_reward(paper_map: SurveyMap) -> None:
    lp = default_params("paper", invalid_move="stay")
    raw = plan(paper_map, method="paper", seed=2, params=lp, smooth=False).route
    smo = plan(paper_map, method="paper", seed=2, params=lp).route
    assert smo.reward == raw.reward
    assert smo.cells[0] == raw.cells[0] and smo.cells[-1] == raw.cells[-1]
    assert smo.targets_visited == raw.targets_visited
    assert length_cells(smo.cells) <= length_cells(raw.cells) + 1e-12


def test_cli_no_smooth_flies_the_learned_route(bundled_maps: dict[str, SurveyMap]) -> None:
    from mavsurv.cli import main

    m = bundled_maps["campus-10x10"]
    args = ["plan", "--grid", str(MISSIONS / "campus-10x10.yaml"), "--method", "exact", "--json"]
    smooth = json.loads(CliRunner().invoke(main, args).stdout)
    raw = json.loads(CliRunner().invoke(main, [*args, "--no-smooth"]).stdout)
    assert [tuple(c) for c in raw["route"]] == list(plan(m, method="exact", smooth=False).route.cells)
    assert [tuple(c) for c in smooth["route"]] == list(plan(m, method="exact").route.cells)
    assert smooth["route"] != raw["route"]
    assert smooth["reward"] == raw["reward"] == pytest.approx(66.4)
    assert smooth["extra"]["smoothed"] is True and raw["extra"]["smoothed"] is False
