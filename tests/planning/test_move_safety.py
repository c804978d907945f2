"""Safe moves: no planned route of any method ever makes an illegal move (property tests over seeded maps)."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mavsurv.errors import MapError
from mavsurv.planning.planner import METHODS, plan
from mavsurv.survey.grid import KING_MOVES, move_allowed, move_table
from mavsurv.survey.random_maps import random_map
from mavsurv.survey.survey_map import SurveyMap

_SETTINGS = settings(max_examples=12, deadline=None, derandomize=True,
                     suppress_health_check=[HealthCheck.too_slow])


def _assert_legal(smap: SurveyMap, cells) -> None:
    assert cells[0] == smap.start
    for a, b in itertools.pairwise(cells):
        move = (b[0] - a[0], b[1] - a[1])
        assert move in KING_MOVES, (a, b)
        assert move_allowed(smap.grid, smap.no_fly, a, move), (a, b)
        if move[0] and move[1]:  # the diagonal rule itself, spelled out
            assert (a[0] + move[0], a[1]) not in smap.no_fly and (a[0], a[1] + move[1]) not in smap.no_fly


def _diagonal_wall_map(seed: int, rows: int, cols: int) -> SurveyMap | None:
    """A map with a diagonal no-fly wall (cells touching only at corners) between start and a target."""
    rng = np.random.default_rng(seed)
    off = int(rng.integers(-1, 2))
    wall = [[r, r + off] for r in range(rows) if 0 <= r + off < cols]
    gap = int(rng.integers(0, len(wall)))  # one cell of the wall left open, or none
    if rng.random() < 0.5:
        del wall[gap]
    data = {
        "name": f"wall-{seed}", "origin": {"lat_deg": 47.4, "lon_deg": 8.5, "alt_m": 400.0},
        "cell_size_m": 20.0, "rows": rows, "cols": cols, "altitude_m": 30.0,
        "start": [0, cols - 1], "end": [1, cols - 1],
        "targets": [{"name": "T1", "cell": [rows - 1, 0]}], "no_fly": wall, "horizon": 40,
    }
    try:
        return SurveyMap.from_dict(data)
    except MapError:  # the wall cuts the target off: a diagonal wall without a gap really is a wall
        return None


@_SETTINGS
@given(seed=st.integers(0, 10_000), method=st.sampled_from(METHODS))
def test_random_maps_plan_legal_routes(seed: int, method: str) -> None:
    smap = random_map(seed, max_no_fly=8)
    res = plan(smap, method=method, seed=seed)
    _assert_legal(smap, res.route.cells)
    raw = plan(smap, method=method, seed=seed, smooth=False)
    _assert_legal(smap, raw.route.cells)


@_SETTINGS
@given(seed=st.integers(0, 10_000), size=st.integers(4, 7), method=st.sampled_from(METHODS))
def test_diagonal_walls_are_never_slipped_through(seed: int, size: int, method: str) -> None:
    smap = _diagonal_wall_map(seed, size, size)
    if smap is None:
        return
    _assert_legal(smap, plan(smap, method=method, seed=seed).route.cells)


def test_a_closed_diagonal_wall_cuts_the_map_in_two() -> None:
    """Cells touching only at corners form a wall: a target behind it is unreachable (exit 2 on load)."""
    wall = [[r, r] for r in range(5)]
    data = {"name": "w", "origin": {"lat_deg": 47.4, "lon_deg": 8.5}, "cell_size_m": 20.0, "rows": 5, "cols": 5,
            "altitude_m": 30.0, "start": [0, 4], "end": [1, 4], "targets": [{"name": "T", "cell": [4, 0]}],
            "no_fly": wall}
    try:
        SurveyMap.from_dict(data)
    except MapError as exc:
        assert "unreachable" in str(exc)
    else:
        raise AssertionError("a diagonal wall was slipped through")


@settings(max_examples=30, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000))
def test_move_table_agrees_with_move_allowed(seed: int) -> None:
    smap = random_map(seed, rows=5, cols=7, max_no_fly=12)
    g = smap.grid
    table = move_table(g, smap.no_fly)
    for cell in g.cells():
        for a, move in enumerate(KING_MOVES):
            dest = (cell[0] + move[0], cell[1] + move[1])
            want = g.index(dest) if move_allowed(g, smap.no_fly, cell, move) else -1
            assert table[g.index(cell), a] == want
