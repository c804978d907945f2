"""map.yaml `objective` and target `weight` (issue 9)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from mavsurv.errors import MapError
from mavsurv.survey.survey_map import SurveyMap

ROOT = Path(__file__).resolve().parents[2]
HARBOUR = ROOT / "missions" / "harbour-patrol-12x12.yaml"


def _data() -> dict:
    return yaml.safe_load(HARBOUR.read_text())


def test_patrol_map_weights_objective_and_no_end() -> None:
    m = SurveyMap.from_yaml(HARBOUR)
    assert m.objective == "patrol"
    assert [t.weight for t in m.targets] == [3.0, 1.0, 2.0, 1.0, 1.0]
    assert m.end == m.start  # no end: it lands where it took off
    again = SurveyMap.from_dict(m.to_dict())
    assert again == m


def test_default_objective_is_route_and_weights_default_to_one() -> None:
    m = SurveyMap.from_yaml(ROOT / "missions" / "paper-6x6.yaml")
    assert m.objective == "route" and {t.weight for t in m.targets} == {1.0}
    assert "objective" not in m.to_dict()


@pytest.mark.parametrize(("change", "field", "words"), [
    ({"objective": "sweep"}, "objective", "'sweep' is not one of route, tour, patrol"),
    ({"targets": [{"name": "a", "cell": [1, 1], "weight": 0}, {"name": "b", "cell": [2, 2]}]},
     "targets[0].weight", "expected a number > 0, got 0"),
    ({"targets": [{"name": "a", "cell": [1, 1], "weight": "heavy"}, {"name": "b", "cell": [2, 2]}]},
     "targets[0].weight", "expected a number > 0"),
    ({"targets": [{"name": "a", "cell": [1, 1]}]}, "targets", "needs at least 2 targets"),
    ({"objective": "route"}, "end", "missing"),
])
def test_bad_patrol_fields_name_the_field(change: dict, field: str, words: str) -> None:
    data = {**_data(), **change}
    with pytest.raises(MapError) as err:
        SurveyMap.from_dict(data, path="m.yaml")
    assert err.value.field == field and words in err.value.message


def test_objective_override_and_200_target_limit() -> None:
    data = _data()
    data["rows"] = data["cols"] = 30
    data["no_fly"] = []
    data["targets"] = [{"name": f"T{i}", "cell": [1 + i // 15, i % 15 * 2]} for i in range(200)]
    assert SurveyMap.from_dict(data).n_targets == 200
    data["end"] = [29, 29]
    with pytest.raises(MapError, match="at most 16 are supported for objective route"):
        SurveyMap.from_dict(data, objective="route")
    data["targets"].append({"name": "extra", "cell": [29, 0]})
    with pytest.raises(MapError, match="201 targets; at most 200"):
        SurveyMap.from_dict(data)
