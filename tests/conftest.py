"""Shared fixtures: paths to the bundled maps."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = ROOT / "missions"


@pytest.fixture(scope="session")
def paper_map_path() -> Path:
    """The paper's 6x6 map."""
    return MISSIONS / "paper-6x6.yaml"


@pytest.fixture(scope="session")
def paper_map(paper_map_path: Path):
    """The paper's 6x6 map, loaded."""
    from mavsurv.survey.survey_map import SurveyMap

    return SurveyMap.from_yaml(paper_map_path)
