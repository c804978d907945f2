"""Fixtures for link tests: emulators on ephemeral loopback ports and small hand-made missions."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import pytest

from mavsurv.mission.items import MavCmd, MavFrame, Mission, MissionItem, MissionType, deg_to_e7

HOME = (47.397742, 8.545594, 488.0)


def small_mission(autopilot: str = "px4", n_waypoints: int = 6, hold_s: float = 0.0) -> Mission:
    """Take-off, ``n_waypoints`` waypoints 15 m apart heading east, land; PX4 or ArduPilot numbering."""
    lat, lon, alt = HOME
    items: list[MissionItem] = []
    if autopilot == "ardupilot":
        items.append(MissionItem(seq=0, frame=MavFrame.GLOBAL, x=deg_to_e7(lat), y=deg_to_e7(lon), z=alt))

    def add(**kw: Any) -> None:
        items.append(MissionItem(seq=len(items), **kw))
    add(command=MavCmd.NAV_TAKEOFF, x=deg_to_e7(lat), y=deg_to_e7(lon), z=20.0, param4=math.nan)
    for i in range(n_waypoints):
        add(command=MavCmd.NAV_WAYPOINT, param1=hold_s, param2=2.0, param4=math.nan,
            x=deg_to_e7(lat + 1e-5 * (i % 2)), y=deg_to_e7(lon + 2e-4 * (i + 1)), z=20.0 + 0.25 * i)
    add(command=MavCmd.NAV_LAND, x=deg_to_e7(lat), y=deg_to_e7(lon + 2e-4 * n_waypoints), z=0.0,
        param4=math.nan)
    fence = tuple(
        MissionItem(seq=i, command=MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, frame=MavFrame.GLOBAL_INT,
                    param1=4.0, x=deg_to_e7(lat + dy), y=deg_to_e7(lon + dx), mission_type=MissionType.FENCE)
        for i, (dy, dx) in enumerate([(-1e-3, -1e-3), (-1e-3, 3e-3), (1e-3, 3e-3), (1e-3, -1e-3)])
    )
    return Mission(items=tuple(items), fence=fence, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt,
                   autopilot=autopilot, name="small")  # type: ignore[arg-type]


@pytest.fixture
def make_mission() -> Callable[..., Mission]:
    """small_mission(autopilot, n_waypoints, hold_s)."""
    return small_mission


@pytest.fixture
def emulator() -> Iterator[Callable[..., Any]]:
    """A factory of emulators (context managers) on ephemeral loopback ports, home at HOME by default."""
    from mavsurv.emulator import Emulator

    @contextmanager
    def make(**kw: Any) -> Iterator[Any]:
        kw.setdefault("home", HOME)
        with Emulator(**kw) as emu:
            yield emu

    yield make
