"""Property (hypothesis): every file parser gives a result or one clean error, never another exception.

Parsers: the map loader (``map.yaml``), QGC ``.plan``, ``QGC WPL 110``
(``.waypoints``, read as either autopilot) and ``route.json``.  Inputs: random
bytes (through the file readers, so undecodable text is covered) and valid
bundled files with a few random edits (characters deleted, replaced, inserted;
numbers swapped for extreme ones).  Derandomized with modest example counts.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mavsurv.errors import MavsurvError
from mavsurv.mission import formats
from mavsurv.planning.route import Route
from mavsurv.survey.survey_map import SurveyMap

ROOT = Path(__file__).resolve().parents[2]
MISSIONS = ROOT / "missions"
PROFILE = settings(max_examples=60, derandomize=True, deadline=None, database=None,
                   suppress_health_check=[HealthCheck.too_slow])

#: (suffix, a valid file of that kind, the reader of a path)
READERS: dict[str, tuple[str, Path, Callable[[str], Any]]] = {
    "map": (".yaml", MISSIONS / "harbour-8x8.yaml", SurveyMap.from_yaml),
    "plan": (".plan", ROOT / "tests" / "mission" / "data" / "qgc-layout.plan", formats.read),
    "wpl-ardupilot": (".waypoints", MISSIONS / "nofly-6x6" / "nofly-6x6.waypoints",
                      lambda p: formats.read(p, autopilot="ardupilot")),
    "wpl-px4": (".waypoints", MISSIONS / "nofly-6x6" / "nofly-6x6.waypoints",
                lambda p: formats.read(p, autopilot="px4")),
    "route": (".json", MISSIONS / "paper-6x6" / "route.json", Route.read),
}

#: Replacements that reach the validators' corners: extremes, wrong types, structure.
TOKENS = ["0", "-1", "1e400", "-1e308", "1e308", "nan", "NaN", "inf", "null", "true", "[]", "{}", '""',
          "[1, 2]", "99999999999999999999", "-0", "0.5", "\t", "\n", ",", ":", "{", "[", "#", "- ", "'", '"']


def _read_bytes(kind: str, data: bytes) -> None:
    suffix, _, reader = READERS[kind]
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / f"fuzz{suffix}"
        path.write_bytes(data)
        try:
            reader(str(path))
        except MavsurvError as exc:
            assert str(exc) and "\n" not in str(exc), repr(exc)  # one clean line


@st.composite
def mutated(draw: st.DrawFn, text: str) -> str:
    out = text
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(out)))
        op = draw(st.sampled_from(["delete", "insert", "replace", "truncate"]))
        if op == "delete":
            out = out[:i] + out[i + draw(st.integers(1, 40)):]
        elif op == "insert":
            out = out[:i] + draw(st.sampled_from(TOKENS)) + out[i:]
        elif op == "replace":
            out = out[:i] + draw(st.text(max_size=3)) + out[i + 1:]
        else:
            out = out[:i]
    return out


@pytest.mark.parametrize("kind", sorted(READERS))
@PROFILE
@given(data=st.binary(max_size=400))
def test_random_bytes_give_a_result_or_one_clean_error(kind, data):
    _read_bytes(kind, data)


@pytest.mark.parametrize("kind", sorted(READERS))
@PROFILE
@given(data=st.data())
def test_mutated_valid_files_give_a_result_or_one_clean_error(kind, data):
    _, valid, _ = READERS[kind]
    text = data.draw(mutated(valid.read_text(encoding="utf-8")))
    _read_bytes(kind, text.encode("utf-8", "surrogatepass"))


@pytest.mark.parametrize("kind", sorted(READERS))
def test_the_unmutated_files_parse(kind):
    _, valid, reader = READERS[kind]
    reader(str(valid))
