"""map.yaml's ``fleet:`` block: read, validated field by field, and written back."""

from __future__ import annotations

from typing import Any

import pytest

from mavsurv.errors import MapError
from mavsurv.survey.fleet_spec import FleetSpec
from mavsurv.survey.survey_map import SurveyMap

HARBOUR = "missions/harbour-patrol-12x12.yaml"


def _with_fleet(fleet: Any, **extra: Any) -> dict[str, Any]:
    d = SurveyMap.from_yaml(HARBOUR).to_dict()
    d["fleet"] = fleet
    d.update(extra)
    return d


def test_fleet_block_round_trips_and_gives_layers() -> None:
    m = SurveyMap.from_dict(_with_fleet({"drones": 2, "endurance_s": 600, "swap_s": 60, "spares": 1,
                                         "base": [0, 0], "layer_m": 4}))
    assert m.fleet == FleetSpec(drones=2, endurance_s=600.0, swap_s=60.0, spares=1, base=(0, 0), layer_m=4.0)
    assert m.fleet.sysids() == (1, 2, 3)
    assert [m.fleet.altitude_m(k, 30.0) for k in (1, 2, 3)] == [30.0, 34.0, 38.0]
    assert SurveyMap.from_dict(m.to_dict()) == m
    assert m.fleet.with_overrides(drones=3).drones == 3
    assert m.fleet.with_overrides(endurance_s=900).endurance_s == 900.0


def test_a_map_without_fleet_has_none() -> None:
    assert SurveyMap.from_yaml(HARBOUR).fleet is None


@pytest.mark.parametrize(("fleet", "field", "words"), [
    ({"drones": 0, "endurance_s": 600}, "fleet.drones", "from 1 to 16"),
    ({"drones": 2.5, "endurance_s": 600}, "fleet.drones", "whole number"),
    ({"drones": 2}, "fleet.endurance_s", "missing"),
    ({"endurance_s": 600}, "fleet.drones", "missing"),
    ({"drones": 2, "endurance_s": -1}, "fleet.endurance_s", "time > 0"),
    ({"drones": 2, "endurance_s": 600, "swap_s": -5}, "fleet.swap_s", ">= 0"),
    ({"drones": 2, "endurance_s": 600, "spares": -1}, "fleet.spares", "from 0"),
    ({"drones": 2, "endurance_s": 600, "layer_m": -1}, "fleet.layer_m", ">= 0"),
    ({"drones": 2, "endurance_s": 600, "base": [99, 0]}, "fleet.base", "outside"),
    ({"drones": 2, "endurance_s": 600, "battery": 3}, "fleet.battery", "unknown field"),
    ([2, 600], "fleet", "expected a mapping"),
])
def test_bad_fleet_fields_name_the_field(fleet: Any, field: str, words: str) -> None:
    with pytest.raises(MapError) as err:
        SurveyMap.from_dict(_with_fleet(fleet))
    assert err.value.field == field
    assert words in err.value.message


def test_a_fleet_needs_a_loop_objective() -> None:
    d = _with_fleet({"drones": 2, "endurance_s": 600})
    d.pop("objective")
    d["end"] = [11, 11]
    with pytest.raises(MapError, match="tour or patrol") as err:
        SurveyMap.from_dict(d)
    assert err.value.field == "fleet"


def test_the_base_may_not_be_a_target_or_no_fly_cell() -> None:
    m = SurveyMap.from_yaml(HARBOUR)
    with pytest.raises(MapError) as err:
        SurveyMap.from_dict(_with_fleet({"drones": 2, "endurance_s": 600, "base": list(m.targets[0].cell)}))
    assert err.value.field == "fleet.base"
