"""Route -> MAVLink mission: take-off, cruise speed, a waypoint per cell, optional patrol loop, land or RTL.

Item layout (PX4 numbering; ArduPilot adds its home slot at seq 0 and shifts
everything, DO_JUMP targets included, by one):

====  ==================  ==========================================================
seq   command             content
====  ==================  ==========================================================
0     NAV_TAKEOFF (22)    start cell, ``altitude_m`` above home
1     DO_CHANGE_SPEED     p1 = 1 (ground speed), p2 = ``speed_m_s``, p3 = -1 (throttle unchanged)
2..   NAV_WAYPOINT (16)   one per route cell (start cell first); p1 hold (``hold_s`` at
                          target cells, ``cell_hold_s`` elsewhere), p2 acceptance radius,
                          p4 yaw NaN (autopilot default)
(n)   DO_JUMP (177)       only with ``loop``: p1 = seq of the start-cell waypoint, p2 = repeats;
                          for a route with a ``loop_span`` (tour/patrol) it follows the waypoint of
                          the loop's last cell and jumps to the loop's second waypoint, so the
                          repeated block is exactly one closed loop; the return leg follows it
last  NAV_LAND (21)       end cell, or NAV_RETURN_TO_LAUNCH (20)
====  ==================  ==========================================================

Payload items (``camera``, :mod:`mavsurv.mission.payload`): with ``roi`` (the
default), ``photo`` or ``video`` each target waypoint is preceded by
DO_SET_ROI_LOCATION on the target and followed by (the photo, then)
DO_SET_ROI_NONE; ``video`` adds VIDEO_START_CAPTURE after DO_CHANGE_SPEED and
VIDEO_STOP_CAPTURE before the last item; ``gimbal_pitch_deg`` adds a gimbal
item after DO_CHANGE_SPEED and after every DO_SET_ROI_NONE.  The loop's
DO_JUMP goes to the first item of the start cell's group (its ROI, if any).

Positions use frame GLOBAL_RELATIVE_ALT_INT (6) (``altitude_frame="relative"``),
GLOBAL_INT (5) with altitudes above mean sea level (``"amsl"``: the map's
ground altitude is added) or GLOBAL_TERRAIN_ALT_INT (11, ``"terrain"``, above
the ground under the vehicle; ArduPilot only).  DO commands use frame MISSION (2).

Margins (``docs/safety.md``, :mod:`mavsurv.mission.margins`): every straight leg
(loop and return-to-launch legs included) must keep the map's ``no_fly_margin_m``
from every no-fly cell, and each waypoint's acceptance radius is capped so that
cutting the corner from anywhere inside its acceptance circle keeps it too; the
mission's ``notes`` say when a radius was capped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

from mavsurv.errors import InputError
from mavsurv.mission import payload
from mavsurv.mission.fence import fence_items
from mavsurv.mission.items import (
    AUTOPILOTS,
    Autopilot,
    MavCmd,
    MavFrame,
    Mission,
    MissionItem,
    MissionType,
    deg_to_e7,
)
from mavsurv.mission.margins import cap_acceptance, cap_note, check_legs, to_grid_m
from mavsurv.planning.route import Route
from mavsurv.survey.grid import Cell

Finish = Literal["land", "rtl"]
AltitudeFrame = Literal["relative", "amsl", "terrain"]
ALTITUDE_FRAMES: tuple[str, ...] = ("relative", "amsl", "terrain")
#: Mission frame of each ``altitude_frame``.
FRAME_OF = {
    "relative": MavFrame.GLOBAL_RELATIVE_ALT_INT,
    "amsl": MavFrame.GLOBAL_INT,
    "terrain": MavFrame.GLOBAL_TERRAIN_ALT_INT,
}
LOOP_FOREVER = -1
"""``loop`` value for an endless patrol (ArduPilot's DO_JUMP repeat -1)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionOptions:
    """How a route becomes a mission.  Defaults are documented in ``docs/mission-files.md``.

    Args:
        autopilot: "px4" (no home slot) or "ardupilot" (home at seq 0).
        hold_s: hover time at target cells (waypoint param1), seconds.
        cell_hold_s: hover time at ordinary cells; 0 flies through.
        acceptance_radius_m: waypoint acceptance radius (param2); None = a quarter of the cell size.
        speed_m_s: cruise ground speed set by DO_CHANGE_SPEED.
        altitude_m: flight altitude above home; None = the map's ``altitude_m``.
        finish: "land" at the end cell or "rtl" (return to launch).
        loop: None or 0 = fly once; N > 0 = DO_JUMP back N more times; -1 = forever (ArduPilot only).
        simplify: drop waypoints in the middle of straight runs (targets, start and end are kept).
        fence: add the geofence (inclusion around the grid, exclusion per no-fly region).
        fence_margin_m: inclusion-fence distance beyond the grid edge; None = the map's ``no_fly_margin_m``.
        camera: payload items, "none", "roi" (default), "photo" or "video" (:mod:`mavsurv.mission.payload`).
        gimbal_pitch_deg: gimbal pitch between targets (negative = down); None = no gimbal item.
        gimbal_command: "manager" (DO_GIMBAL_MANAGER_PITCHYAW) or "mount" (DO_MOUNT_CONTROL, older ArduPilot).
        altitude_frame: "relative" (to home, default), "amsl" or "terrain" (ArduPilot only).
    """

    autopilot: Autopilot = "px4"
    hold_s: float = 5.0
    cell_hold_s: float = 0.0
    acceptance_radius_m: float | None = None
    speed_m_s: float = 5.0
    altitude_m: float | None = None
    finish: Finish = "land"
    loop: int | None = None
    simplify: bool = False
    fence: bool = True
    fence_margin_m: float | None = None
    camera: payload.Camera = "roi"
    gimbal_pitch_deg: float | None = None
    gimbal_command: payload.GimbalCommand = "manager"
    altitude_frame: AltitudeFrame = "relative"

    def __post_init__(self) -> None:
        if self.autopilot not in AUTOPILOTS:
            raise ValueError(f"autopilot={self.autopilot!r} not understood.")
        for name in ("hold_s", "cell_hold_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}={v} not understood.")
        if self.acceptance_radius_m is not None and not (
            math.isfinite(self.acceptance_radius_m) and self.acceptance_radius_m > 0
        ):
            raise ValueError(f"acceptance_radius_m={self.acceptance_radius_m} not understood.")
        if not (math.isfinite(self.speed_m_s) and self.speed_m_s > 0):
            raise ValueError(f"speed_m_s={self.speed_m_s} not understood.")
        if self.altitude_m is not None and not (math.isfinite(self.altitude_m) and self.altitude_m > 0):
            raise ValueError(f"altitude_m={self.altitude_m} not understood.")
        if self.finish not in ("land", "rtl"):
            raise ValueError(f"finish={self.finish!r} not understood.")
        if self.loop is not None and (isinstance(self.loop, bool) or not isinstance(self.loop, int) or self.loop < -1):
            raise ValueError(f"loop={self.loop!r} not understood.")
        if self.fence_margin_m is not None and not (math.isfinite(self.fence_margin_m) and self.fence_margin_m >= 0):
            raise ValueError(f"fence_margin_m={self.fence_margin_m} not understood.")
        if self.camera not in payload.CAMERAS:
            raise ValueError(f"camera={self.camera!r} not understood ({', '.join(payload.CAMERAS)}).")
        if self.gimbal_command not in payload.GIMBAL_COMMANDS:
            raise ValueError(f"gimbal_command={self.gimbal_command!r} not understood (manager or mount).")
        if self.gimbal_pitch_deg is not None:
            payload.gimbal_pitch(self.gimbal_pitch_deg, self.gimbal_command)  # raises for a bad angle
        if self.altitude_frame not in ALTITUDE_FRAMES:
            raise ValueError(f"altitude_frame={self.altitude_frame!r} not understood (relative, amsl or terrain).")


def simplify_cells(cells: tuple[Cell, ...], keep: frozenset[Cell]) -> tuple[int, ...]:
    """Indices of the cells kept when straight runs are merged.

    A cell is dropped when the route goes straight through it (same king move in
    and out) and it is not in ``keep``; the first and last cells always stay.

    >>> simplify_cells(((0, 0), (0, 1), (0, 2), (1, 3), (2, 4)), frozenset())
    (0, 2, 4)
    >>> simplify_cells(((0, 0), (0, 1), (0, 2)), frozenset({(0, 1)}))
    (0, 1, 2)
    """
    kept = [0]
    for i in range(1, len(cells) - 1):
        a, b, c = cells[i - 1], cells[i], cells[i + 1]
        straight = (b[0] - a[0], b[1] - a[1]) == (c[0] - b[0], c[1] - b[1])
        if not straight or b in keep:
            kept.append(i)
    if len(cells) > 1:
        kept.append(len(cells) - 1)
    return tuple(kept)


def _check_loop_leg(route: Route) -> None:
    """The DO_JUMP flies straight from the last waypoint back to the first: refuse if that crosses no-fly cells."""
    smap = route.survey_map
    (r0, c0), (r1, c1) = route.cells[-1], route.cells[0]
    steps = 64 * max(abs(r1 - r0), abs(c1 - c0), 1)
    for k in range(steps + 1):
        r = r0 + (r1 - r0) * k / steps
        c = c0 + (c1 - c0) * k / steps
        cell = (round(r), round(c))
        # Only the open interior counts: touching a corner of a no-fly cell is not entering it.
        inside = abs(r - cell[0]) < 0.5 - 1e-9 and abs(c - cell[1]) < 0.5 - 1e-9
        if inside and cell in smap.no_fly:
            raise InputError(
                f"--loop: the straight leg from the end cell {list(route.cells[-1])} back to the start cell "
                f"{list(route.cells[0])} crosses no-fly cell {list(cell)}"
            )


def home_item(lat_deg: float, lon_deg: float, alt_m: float) -> MissionItem:
    """ArduPilot's home slot (seq 0): a NAV_WAYPOINT at home, altitude AMSL, frame GLOBAL_INT.

    This is what MAVSDK's .plan import puts at seq 0 for ArduPilot, and what
    the vehicle overwrites with its real home on upload.
    """
    return MissionItem(
        seq=0,
        frame=MavFrame.GLOBAL_INT,
        command=MavCmd.NAV_WAYPOINT,
        x=deg_to_e7(lat_deg),
        y=deg_to_e7(lon_deg),
        z=float(alt_m),
    )


def build_mission(route: Route, opts: MissionOptions | None = None) -> Mission:
    """Turn a route into a mission in ``opts.autopilot``'s numbering.

    Raises:
        InputError: for a patrol loop that cannot be expressed (``loop=-1`` on PX4).
    """
    opts = opts or MissionOptions()
    smap = route.survey_map
    grid = smap.grid
    if opts.loop == LOOP_FOREVER and opts.autopilot == "px4":
        raise InputError(
            "--loop forever cannot be expressed for PX4: its DO_JUMP needs a repeat count "
            "(use e.g. --loop 1000, or --autopilot ardupilot)"
        )
    span = route.loop_span
    if opts.loop and span is None:
        _check_loop_leg(route)
    if opts.altitude_frame == "terrain" and opts.autopilot == "px4":
        # PX4 takes global and relative-altitude frames only: its mission parser has no case for
        # the terrain frames (PX4-Autopilot src/modules/mavlink/mavlink_mission.cpp
        # parse_mavlink_mission_item, inferred); ArduPilot flies them with terrain data.
        raise InputError(
            "--altitude-frame terrain is not supported by PX4 missions (no terrain frame); "
            "use --autopilot ardupilot (which needs terrain data on board) or --altitude-frame relative or amsl"
        )
    frame = FRAME_OF[opts.altitude_frame]
    # AMSL: the map's ground altitude plus the height; relative and terrain: the height itself.
    ground_m = grid.alt_m if opts.altitude_frame == "amsl" else 0.0
    alt_m = (opts.altitude_m if opts.altitude_m is not None else smap.altitude_m) + ground_m
    radius_m = opts.acceptance_radius_m if opts.acceptance_radius_m is not None else grid.cell_size_m / 4
    targets = frozenset(smap.target_cells)
    cells = route.cells
    idx = simplify_cells(cells, targets) if opts.simplify else tuple(range(len(cells)))
    if span is not None:  # the loop's ends stay waypoints: the DO_JUMP block is cells[i0 + 1 .. i1]
        idx = tuple(sorted({*idx, span[0], span[1]}))

    def pos(cell: Cell) -> tuple[int, int]:
        lat, lon = grid.cell_to_latlon(cell)
        return deg_to_e7(lat), deg_to_e7(lon)

    items: list[MissionItem] = []

    def add(**kw: object) -> int:
        items.append(MissionItem(seq=len(items), **kw))  # type: ignore[arg-type]
        return len(items) - 1

    def put(item: MissionItem) -> int:
        items.append(replace(item, seq=len(items)))
        return len(items) - 1

    camera = opts.camera
    gimbal = (payload.gimbal_pitch(opts.gimbal_pitch_deg, opts.gimbal_command, opts.autopilot)
              if opts.gimbal_pitch_deg is not None else None)
    photos = 0
    x0, y0 = pos(cells[0])
    add(command=MavCmd.NAV_TAKEOFF, frame=frame, x=x0, y=y0, z=alt_m, param4=math.nan)
    add(command=MavCmd.DO_CHANGE_SPEED, frame=MavFrame.MISSION, param1=1.0, param2=opts.speed_m_s, param3=-1.0)
    if gimbal is not None:
        put(gimbal)
    if camera == "video":
        put(payload.video_start())
    target_seqs: dict[str, int] = {}
    loop_target = -1
    for i in idx:
        cell = cells[i]
        x, y = pos(cell)
        t = smap.target_at(cell)
        watch = t is not None and cell in targets and camera != "none"
        first = len(items)
        if watch:
            put(payload.roi_location(x, y, ground_m, frame))  # the target on the ground
        hold = opts.hold_s if cell in targets else opts.cell_hold_s
        seq = add(command=MavCmd.NAV_WAYPOINT, frame=frame, param1=hold, param2=radius_m, x=x, y=y, z=alt_m,
                  param4=math.nan)
        if watch:
            if camera == "photo":
                photos += 1
                put(payload.photo(opts.autopilot, photos))
            put(payload.roi_none())
            if gimbal is not None:
                put(gimbal)
        if loop_target < 0 and (span is None or i > span[0]):
            loop_target = first  # the loop block starts with this waypoint's group (its ROI, if any)
        if t is not None:
            target_seqs.setdefault(t.name, seq)
        if opts.loop and span is not None and i == span[1]:
            add(command=MavCmd.DO_JUMP, frame=MavFrame.MISSION, param1=float(loop_target), param2=float(opts.loop))
    if opts.loop and span is None:
        add(command=MavCmd.DO_JUMP, frame=MavFrame.MISSION, param1=float(loop_target), param2=float(opts.loop))
    if camera == "video":
        put(payload.video_stop())
    if opts.finish == "land":
        xe, ye = pos(cells[-1])
        add(command=MavCmd.NAV_LAND, frame=frame, x=xe, y=ye, z=ground_m, param4=math.nan)
    else:
        add(command=MavCmd.NAV_RETURN_TO_LAUNCH, frame=MavFrame.MISSION)

    home_lat, home_lon = grid.cell_to_latlon(smap.start)
    safe_items, notes = _keep_margin(route, items)
    margin = opts.fence_margin_m if opts.fence_margin_m is not None else smap.no_fly_margin_m
    mission = Mission(
        items=safe_items,
        notes=notes,
        fence=fence_items(smap, margin) if opts.fence else (),
        home_lat_deg=home_lat,
        home_lon_deg=home_lon,
        home_alt_m=grid.alt_m,
        autopilot="px4",
        cruise_speed_m_s=opts.speed_m_s,
        name=smap.name,
        target_seqs=target_seqs,
    )
    return convert_autopilot(mission, opts.autopilot)


def _keep_margin(route: Route, items: list[MissionItem]) -> tuple[tuple[MissionItem, ...], tuple[str, ...]]:
    """Refuse legs that break the no-fly margin; cap acceptance radii so corner cutting keeps it."""
    smap = route.survey_map
    margin_m = smap.no_fly_margin_m
    home = to_grid_m(smap, *smap.grid.cell_to_latlon(smap.start))
    check_legs(smap, items, margin_m, home)
    capped_items, capped = cap_acceptance(smap, items, margin_m, home)
    note = cap_note(capped, margin_m)
    return capped_items, ((note,) if note else ())


def convert_autopilot(mission: Mission, autopilot: Autopilot) -> Mission:
    """Renumber a mission for another autopilot.

    PX4 -> ArduPilot inserts the home slot (from ``home_*``) at seq 0 and adds 1
    to every seq and DO_JUMP target; ArduPilot -> PX4 drops ``items[0]`` and
    subtracts 1.  Fence and rally items are numbered on their own and stay.

    Raises:
        InputError: if an ArduPilot DO_JUMP targets the home slot (seq 0) or repeats
            forever (-1), which PX4 cannot express.
    """
    if autopilot not in AUTOPILOTS:
        raise InputError(f"autopilot {autopilot!r} not supported (px4 or ardupilot)")
    if autopilot == mission.autopilot:
        return mission
    if autopilot == "ardupilot":
        home = home_item(mission.home_lat_deg, mission.home_lon_deg, mission.home_alt_m)
        shift = 1
        body = [home] + [_shift(it, shift) for it in mission.items]
    else:
        shift = -1
        for it in mission.items[1:]:
            if it.command == MavCmd.DO_JUMP and it.param1 < 1:
                raise InputError(f"item {it.seq}: DO_JUMP to the home slot has no PX4 equivalent")
            if it.command == MavCmd.DO_JUMP and it.param2 < 0:
                raise InputError(
                    f"item {it.seq}: DO_JUMP repeating forever (-1) has no PX4 equivalent; give a repeat count"
                )
        body = [_shift(it, shift) for it in mission.items[1:]]
    return replace(
        mission,
        items=tuple(body),
        autopilot=autopilot,
        target_seqs={k: v + shift for k, v in mission.target_seqs.items()},
    )


def _shift(it: MissionItem, d: int) -> MissionItem:
    if it.command == MavCmd.DO_JUMP and it.mission_type == MissionType.MISSION:
        return replace(it, seq=it.seq + d, param1=it.param1 + d)
    return replace(it, seq=it.seq + d)
