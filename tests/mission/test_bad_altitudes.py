"""Non-finite or absurd altitudes and params in mission files are refused, naming file and item."""

from __future__ import annotations

from pathlib import Path

import pytest

from mavsurv.errors import PlanFormatError
from mavsurv.mission import formats

HOME = "0\t0\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1\n"


@pytest.mark.parametrize(("z", "words"), [("inf", "inf"), ("nan", "altitude"), ("1e12", "beyond")])
def test_waypoint_altitude_refused(tmp_path: Path, z: str, words: str) -> None:
    p = tmp_path / "bad.waypoints"
    p.write_text("QGC WPL 110\n" + HOME + f"1\t0\t3\t16\t0\t0\t0\t0\t47.397742\t8.545594\t{z}\t1\n")
    with pytest.raises(PlanFormatError) as info:
        formats.read(p)
    assert info.value.item == 1
    assert str(p) in str(info.value) and words in str(info.value)


def test_infinite_param_refused(tmp_path: Path) -> None:
    p = tmp_path / "bad.waypoints"
    p.write_text("QGC WPL 110\n" + HOME + "1\t0\t3\t16\tinf\t0\t0\t0\t47.397742\t8.545594\t30\t1\n")
    with pytest.raises(PlanFormatError, match="param1"):
        formats.read(p)
