"""Fixtures of the planner tests: a tiny map, the bundled maps and their MDPs."""

from __future__ import annotations

from pathlib import Path

import pytest

from mavsurv.planning.mdp import PatrolMDP
from mavsurv.survey.survey_map import SurveyMap

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
TINY = {
    "name": "tiny-3x3", "origin": {"lat_deg": 47.4, "lon_deg": 8.5, "alt_m": 400.0},
    "cell_size_m": 10, "rows": 3, "cols": 3, "altitude_m": 20,
    "start": [0, 0], "end": [0, 2], "targets": [{"name": "a", "cell": [2, 1]}], "horizon": 6,
}


@pytest.fixture(scope="session")
def tiny_map() -> SurveyMap:
    """3x3, one target; optimum 14.4 (target at action 2: 4.8, destination at 4: 9.6)."""
    return SurveyMap.from_dict(TINY)


@pytest.fixture(scope="session")
def paper_mdp(paper_map: SurveyMap) -> PatrolMDP:
    """The paper map's MDP."""
    return PatrolMDP.from_map(paper_map)


@pytest.fixture(scope="session")
def bundled_maps() -> dict[str, SurveyMap]:
    """Every route map (objective route) in missions/, by name: the paper's planner's maps."""
    maps = {p.stem: SurveyMap.from_yaml(p) for p in sorted(MISSIONS.glob("*.yaml"))}
    return {name: m for name, m in maps.items() if m.objective == "route"}


@pytest.fixture(scope="session")
def bundled_loop_maps() -> dict[str, SurveyMap]:
    """Every one-drone map in missions/ with objective tour or patrol, by name (fleet maps: docs/fleet.md)."""
    maps = {p.stem: SurveyMap.from_yaml(p) for p in sorted(MISSIONS.glob("*.yaml"))}
    return {name: m for name, m in maps.items() if m.objective != "route" and m.fleet is None}
