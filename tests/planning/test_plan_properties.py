"""Property (hypothesis): every map that loads plans a legal route, with every planner.

Maps are drawn as raw ``map.yaml`` mappings (grid size, start, end, targets,
no-fly cells, horizon); those the loader refuses are skipped, the others must
give routes whose every step passes :func:`mavsurv.survey.grid.move_allowed`
(no no-fly cell entered, no no-fly corner cut) and that start at the start.
Derandomized, few examples: a fixed, cheap CI cost.
"""

from __future__ import annotations

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from mavsurv.errors import MapError
from mavsurv.planning.planner import METHODS, plan
from mavsurv.survey.grid import move_allowed
from mavsurv.survey.survey_map import SurveyMap

PROFILE = settings(max_examples=25, derandomize=True, deadline=None, database=None,
                   suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


@st.composite
def map_dicts(draw: st.DrawFn) -> dict[str, object]:
    rows = draw(st.integers(2, 6))
    cols = draw(st.integers(2, 6))
    cell = st.tuples(st.integers(0, rows - 1), st.integers(0, cols - 1)).map(list)
    n_targets = draw(st.integers(1, 3))
    return {
        "name": "prop",
        "origin": {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_m": 488.0},
        "cell_size_m": draw(st.sampled_from([0.5, 5.0, 20.0])),
        "rows": rows, "cols": cols,
        "rotation_deg": draw(st.sampled_from([0.0, 30.0, -90.0])),
        "altitude_m": 30.0,
        "start": draw(cell), "end": draw(cell),
        "targets": [{"name": f"T{i}", "cell": draw(cell)} for i in range(n_targets)],
        "no_fly": draw(st.lists(cell, max_size=rows * cols // 3)),
        "horizon": draw(st.integers(4, 24)),
    }


def _loads(data: dict[str, object]) -> SurveyMap | None:
    try:
        return SurveyMap.from_dict(data)
    except MapError:
        return None


@PROFILE
@given(data=map_dicts(), method=st.sampled_from(METHODS))
def test_every_loadable_map_plans_a_legal_route(data, method):
    smap = _loads(data)
    assume(smap is not None)
    assert smap is not None
    route = plan(smap, method=method, seed=0).route
    cells = list(route.cells)
    assert cells[0] == smap.start
    for a, b in zip(cells, cells[1:]):
        move = (b[0] - a[0], b[1] - a[1])
        assert move_allowed(smap.grid, smap.no_fly, a, move), (a, b, sorted(smap.no_fly))
    assert not set(cells) & smap.no_fly
