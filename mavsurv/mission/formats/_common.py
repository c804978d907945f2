"""Helpers shared by the mission file formats: number text, frame mapping, coordinate checks."""

from __future__ import annotations

import math

from mavsurv.errors import PlanFormatError
from mavsurv.mission.items import GLOBAL_FRAMES, INT_FRAME, PLAIN_FRAME, MavCmd, MavFrame

KNOWN_COMMANDS = frozenset(int(c) for c in MavCmd)
#: Frames a mission file may use (autopilots fly global frames; MISSION is for DO commands).
KNOWN_FRAMES = frozenset(int(f) for f in MavFrame) - {int(MavFrame.LOCAL_NED), int(MavFrame.LOCAL_ENU)}
GLOBAL_FRAME_INTS = frozenset(int(f) for f in GLOBAL_FRAMES)


def canonical_frame(frame: int) -> int:
    """Files use the non-INT global frames; the model uses the INT twins (3 -> 6, 0 -> 5, 10 -> 11)."""
    return int(INT_FRAME.get(frame, frame))  # type: ignore[call-overload]


def file_frame(frame: int) -> int:
    """The model's frame as written to a file (6 -> 3, 5 -> 0, 11 -> 10)."""
    return int(PLAIN_FRAME.get(frame, frame))  # type: ignore[call-overload]


def command_name(command: int) -> str:
    """``NAV_WAYPOINT`` for 16, or the number as text for a command we do not name."""
    try:
        return MavCmd(command).name
    except ValueError:
        return str(command)


def e7_text(v: int) -> str:
    """Exact decimal text of a degE7 integer: 7 decimals, no float rounding.

    >>> e7_text(473977419), e7_text(-5), e7_text(0)
    ('47.3977419', '-0.0000005', '0.0000000')
    """
    sign = "-" if v < 0 else ""
    whole, frac = divmod(abs(v), 10_000_000)
    return f"{sign}{whole}.{frac:07d}"


def float_text(v: float) -> str:
    """Shortest text that reads back to the same float (``repr``); NaN as ``nan``."""
    return "nan" if math.isnan(v) else repr(float(v))


def check_latlon(path: str, item: int | str | None, lat: float, lon: float) -> None:
    """Raise :class:`PlanFormatError` unless (lat, lon) are finite degrees in range."""
    if not (math.isfinite(lat) and -90.0 <= lat <= 90.0):
        raise PlanFormatError(path, f"latitude {lat} is not in [-90, 90]", item)
    if not (math.isfinite(lon) and -180.0 <= lon <= 180.0):
        raise PlanFormatError(path, f"longitude {lon} is not in [-180, 180]", item)


def check_command_frame(path: str, item: int | str | None, command: int, frame: int) -> None:
    """Raise :class:`PlanFormatError` for a command or frame mavsurv does not know."""
    if command not in KNOWN_COMMANDS:
        raise PlanFormatError(path, f"unknown command {command}", item)
    if frame not in KNOWN_FRAMES:
        raise PlanFormatError(path, f"frame {frame} not supported (global frames or MISSION only)", item)
