"""``QGC WPL 110`` text missions (``.waypoints``), as Mission Planner, MAVProxy and pymavlink read them.

Layout: the header line ``QGC WPL 110``, then one tab-separated row of 12
columns per item::

    INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 LAT/X LON/Y ALT/Z AUTOCONTINUE

Row 0 is always home (frame 0, altitude AMSL).  For a PX4 mission the planned
home is written as row 0 too and dropped again on reading (``autopilot="px4"``),
shifting DO_JUMP targets by one.  Frames are written in their non-INT form
(3 = relative altitude) as every ground station writes them; the model keeps
the INT twins.  Latitude/longitude are written from the degE7 integers with
exactly 7 decimals, so they read back to the same integers; other numbers use
``repr`` (shortest exact text), NaN as ``nan``.  The format holds no fence or
rally points: those are lost (use ``.plan``).
"""

from __future__ import annotations

import math
from pathlib import PurePath

from mavsurv.errors import PlanFormatError
from mavsurv.mission.builder import convert_autopilot
from mavsurv.mission.items import AUTOPILOTS, Autopilot, MavCmd, Mission, MissionItem

from ._common import (
    GLOBAL_FRAME_INTS,
    canonical_frame,
    check_command_frame,
    check_latlon,
    e7_text,
    file_frame,
    float_text,
)

HEADER = "QGC WPL 110"
N_COLUMNS = 12


def _row(it: MissionItem) -> str:
    glob = it.frame in GLOBAL_FRAME_INTS
    x = e7_text(it.x) if glob else str(it.x)
    y = e7_text(it.y) if glob else str(it.y)
    cols = [
        str(it.seq), str(it.current), str(file_frame(it.frame)), str(it.command),
        float_text(it.param1), float_text(it.param2), float_text(it.param3), float_text(it.param4),
        x, y, float_text(it.z), str(it.autocontinue),
    ]
    return "\t".join(cols)


def dumps(mission: Mission) -> str:
    """The ``QGC WPL 110`` text of ``mission`` (home in row 0 for either autopilot)."""
    rows = convert_autopilot(mission, "ardupilot").items
    return "\n".join([HEADER, *(_row(it) for it in rows)]) + "\n"


def _int(path: str, text: str, what: str, row: int) -> int:
    try:
        v = float(text)
    except ValueError:
        raise PlanFormatError(path, f"{what} {text!r} is not a number", row) from None
    if not (math.isfinite(v) and v == int(v)):
        raise PlanFormatError(path, f"{what} {text!r} is not a whole number", row)
    return int(v)


def _float(path: str, text: str, what: str, row: int) -> float:
    try:
        return float(text)
    except ValueError:
        raise PlanFormatError(path, f"{what} {text!r} is not a number", row) from None


def loads(text: str, path: str = "<waypoints>", autopilot: Autopilot = "ardupilot") -> Mission:
    """Parse ``QGC WPL 110`` text.

    Args:
        text: the file's text.
        path: the file name, for messages.
        autopilot: the numbering of the returned mission: "ardupilot" keeps row 0
            as the home slot, "px4" drops it (it becomes the planned home).

    Raises:
        PlanFormatError: naming the file and the row at fault.
    """
    if autopilot not in AUTOPILOTS:
        raise PlanFormatError(path, f"autopilot {autopilot!r} not supported")
    lines = text.splitlines()
    if not lines or not lines[0].strip():
        raise PlanFormatError(path, f"empty file ('{HEADER}' header expected)")
    head = lines[0].split()
    if len(head) == 3 and head[:2] == ["QGC", "WPL"]:
        if head[2] != "110":
            raise PlanFormatError(path, f"WPL version {head[2]} not supported (110 expected)")
    else:
        raise PlanFormatError(path, f"not a waypoint file (first line {lines[0][:40]!r}, '{HEADER}' expected)")

    rows: list[MissionItem] = []
    for lineno, line in enumerate(lines[1:], start=2):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        cols = line.rstrip("\r\n").split("\t")
        if len(cols) != N_COLUMNS:
            cols = line.split()  # pymavlink accepts any whitespace; so do we
        row = len(rows)
        if len(cols) != N_COLUMNS:
            raise PlanFormatError(
                path, f"line {lineno}: {N_COLUMNS} tab-separated columns expected, got {len(cols)}", row
            )
        index = _int(path, cols[0], "index", row)
        if index != row:
            raise PlanFormatError(path, f"line {lineno}: index {index}, expected {row} (rows must run 0..n-1)", row)
        current = _int(path, cols[1], "current", row)
        frame = _int(path, cols[2], "frame", row)
        command = _int(path, cols[3], "command", row)
        if row == 0 and command == 0:
            command = MavCmd.NAV_WAYPOINT  # Mission Planner's home row, as pymavlink reads it
        check_command_frame(path, row, command, frame)
        p = [_float(path, cols[4 + k], f"param{k + 1}", row) for k in range(4)]
        lat = _float(path, cols[8], "latitude/x", row)
        lon = _float(path, cols[9], "longitude/y", row)
        z = _float(path, cols[10], "altitude/z", row)
        auto = _int(path, cols[11], "autocontinue", row)
        frame_m = canonical_frame(frame)
        if frame_m in GLOBAL_FRAME_INTS:
            check_latlon(path, row, lat, lon)
            x, y = round(lat * 1e7), round(lon * 1e7)
        else:
            x, y = (0 if not math.isfinite(v) else round(v) for v in (lat, lon))
        try:
            rows.append(
                MissionItem(
                    seq=row, current=current, frame=frame_m, command=command, autocontinue=auto,
                    param1=p[0], param2=p[1], param3=p[2], param4=p[3], x=x, y=y, z=z,
                )
            )
        except ValueError as exc:
            raise PlanFormatError(path, str(exc).rstrip("."), row) from None
    if not rows:
        raise PlanFormatError(path, "no rows: row 0 (home) is required")
    home = rows[0]
    if home.frame not in GLOBAL_FRAME_INTS:
        raise PlanFormatError(path, "row 0 (home) must have a global frame", 0)
    if not math.isfinite(home.z):
        raise PlanFormatError(path, "row 0 (home) altitude is not a number", 0)
    for it in rows:
        if it.command == MavCmd.DO_JUMP:
            t = it.param1
            if t == 0:
                raise PlanFormatError(path, "DO_JUMP to row 0 (home) not supported", it.seq)
            if not (math.isfinite(t) and t == int(t) and 1 <= t < len(rows) and t != it.seq):
                raise PlanFormatError(path, f"DO_JUMP to row {t:g}, which does not exist", it.seq)
    try:
        mission = Mission(
            items=tuple(rows),
            home_lat_deg=home.lat_deg,
            home_lon_deg=home.lon_deg,
            home_alt_m=home.z,
            autopilot="ardupilot",
            name=PurePath(path).stem or "mission",
        )
        return convert_autopilot(mission, autopilot)
    except ValueError as exc:
        raise PlanFormatError(path, str(exc).rstrip(".")) from None
