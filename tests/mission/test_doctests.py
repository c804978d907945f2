"""The ``>>>`` examples in the mission modules run and hold."""

from __future__ import annotations

import doctest
import importlib

import pytest


@pytest.mark.parametrize(
    "name", ["mavsurv.mission.items", "mavsurv.mission.builder", "mavsurv.mission.fence", "mavsurv.mission.formats._common"]
)
def test_doctests(name):
    mod = importlib.import_module(name)
    res = doctest.testmod(mod)
    assert res.failed == 0 and res.attempted > 0
