"""The mission model: MISSION_ITEM_INT as a frozen record, plus the MAVLink enums we use.

No pymavlink here: the enum values are copied from MAVLink's ``common.xml`` and a
test checks them against pymavlink's.  Latitude and longitude are stored as the
wire's integers (degrees x 1e7, ``x``/``y``); :func:`deg_to_e7` rounds, never truncates.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, replace
from enum import IntEnum
from typing import Literal

Autopilot = Literal["px4", "ardupilot"]
AUTOPILOTS: tuple[str, ...] = ("px4", "ardupilot")


class MavCmd(IntEnum):
    """MAV_CMD values used by mavsurv (common.xml)."""

    NAV_WAYPOINT = 16
    NAV_LOITER_UNLIM = 17
    NAV_LOITER_TURNS = 18
    NAV_LOITER_TIME = 19
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    NAV_LOITER_TO_ALT = 31
    NAV_VTOL_TAKEOFF = 84
    NAV_VTOL_LAND = 85
    NAV_DELAY = 93
    CONDITION_DELAY = 112
    CONDITION_YAW = 115
    DO_SET_MODE = 176
    DO_JUMP = 177
    DO_CHANGE_SPEED = 178
    DO_SET_HOME = 179
    DO_SET_SERVO = 183
    DO_LAND_START = 189
    DO_PAUSE_CONTINUE = 193
    DO_SET_ROI_LOCATION = 195
    DO_SET_ROI_NONE = 197
    DO_SET_ROI = 201
    DO_DIGICAM_CONTROL = 203
    DO_MOUNT_CONTROL = 205
    DO_SET_CAM_TRIGG_DIST = 206
    DO_FENCE_ENABLE = 207
    DO_SET_MISSION_CURRENT = 224
    COMPONENT_ARM_DISARM = 400
    MISSION_START = 300
    SET_MESSAGE_INTERVAL = 511
    REQUEST_MESSAGE = 512
    DO_GIMBAL_MANAGER_PITCHYAW = 1000
    IMAGE_START_CAPTURE = 2000
    IMAGE_STOP_CAPTURE = 2001
    VIDEO_START_CAPTURE = 2500
    VIDEO_STOP_CAPTURE = 2501
    NAV_FENCE_RETURN_POINT = 5000
    NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
    NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
    NAV_FENCE_CIRCLE_INCLUSION = 5003
    NAV_FENCE_CIRCLE_EXCLUSION = 5004
    NAV_RALLY_POINT = 5100


class MavFrame(IntEnum):
    """MAV_FRAME values (common.xml)."""

    GLOBAL = 0
    LOCAL_NED = 1
    MISSION = 2
    GLOBAL_RELATIVE_ALT = 3
    LOCAL_ENU = 4
    GLOBAL_INT = 5
    GLOBAL_RELATIVE_ALT_INT = 6
    GLOBAL_TERRAIN_ALT = 10
    GLOBAL_TERRAIN_ALT_INT = 11


class MissionType(IntEnum):
    """MAV_MISSION_TYPE (common.xml)."""

    MISSION = 0
    FENCE = 1
    RALLY = 2
    ALL = 255


class MavMissionResult(IntEnum):
    """MAV_MISSION_RESULT (common.xml)."""

    MAV_MISSION_ACCEPTED = 0
    MAV_MISSION_ERROR = 1
    MAV_MISSION_UNSUPPORTED_FRAME = 2
    MAV_MISSION_UNSUPPORTED = 3
    MAV_MISSION_NO_SPACE = 4
    MAV_MISSION_INVALID = 5
    MAV_MISSION_INVALID_PARAM1 = 6
    MAV_MISSION_INVALID_PARAM2 = 7
    MAV_MISSION_INVALID_PARAM3 = 8
    MAV_MISSION_INVALID_PARAM4 = 9
    MAV_MISSION_INVALID_PARAM5_X = 10
    MAV_MISSION_INVALID_PARAM6_Y = 11
    MAV_MISSION_INVALID_PARAM7 = 12
    MAV_MISSION_INVALID_SEQUENCE = 13
    MAV_MISSION_DENIED = 14
    MAV_MISSION_OPERATION_CANCELLED = 15


#: Frames whose x/y are latitude/longitude.
GLOBAL_FRAMES = frozenset(
    {
        MavFrame.GLOBAL,
        MavFrame.GLOBAL_RELATIVE_ALT,
        MavFrame.GLOBAL_INT,
        MavFrame.GLOBAL_RELATIVE_ALT_INT,
        MavFrame.GLOBAL_TERRAIN_ALT,
        MavFrame.GLOBAL_TERRAIN_ALT_INT,
    }
)

#: Non-INT frame -> INT twin (QGC files and MAVProxy use the non-INT ones with scaled ints).
INT_FRAME = {
    MavFrame.GLOBAL: MavFrame.GLOBAL_INT,
    MavFrame.GLOBAL_RELATIVE_ALT: MavFrame.GLOBAL_RELATIVE_ALT_INT,
    MavFrame.GLOBAL_TERRAIN_ALT: MavFrame.GLOBAL_TERRAIN_ALT_INT,
}
#: INT frame -> non-INT twin.
PLAIN_FRAME = {v: k for k, v in INT_FRAME.items()}


def deg_to_e7(deg: float) -> int:
    """Degrees -> degrees x 1e7 as the wire's int32, rounded to nearest.

    >>> deg_to_e7(47.3977419)
    473977419
    >>> deg_to_e7(8.54559449999)
    85455945
    """
    if not math.isfinite(deg):
        raise ValueError(f"coordinate {deg} not understood.")
    return round(deg * 1e7)


def e7_to_deg(e7: int) -> float:
    """Degrees x 1e7 -> degrees."""
    return e7 / 1e7


def same_frame(a: int, b: int) -> bool:
    """Whether two frames mean the same thing (3 and 6 differ only in how x/y are encoded).

    >>> same_frame(3, 6), same_frame(0, 6)
    (True, False)
    """
    return int(INT_FRAME.get(a, a)) == int(INT_FRAME.get(b, b))  # type: ignore[call-overload]


#: Largest altitude magnitude accepted on a position item (the Kármán line), metres.
MAX_ABS_ALT_M = 100_000.0


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionItem:
    """One mission item, field for field as MAVLink's MISSION_ITEM_INT.

    ``x``/``y`` are latitude/longitude in degrees x 1e7 for global frames
    (``param5``/``param6`` as plain numbers otherwise); ``z`` is param7, the
    altitude in metres in the item's frame.  NaN params mean "not set".
    """

    seq: int
    frame: int = MavFrame.GLOBAL_RELATIVE_ALT_INT
    command: int = MavCmd.NAV_WAYPOINT
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    mission_type: int = MissionType.MISSION

    def __post_init__(self) -> None:
        if not 0 <= self.seq <= 65535:
            raise ValueError(f"seq={self.seq} not understood.")
        if not 0 <= self.frame <= 255:
            raise ValueError(f"frame={self.frame} not understood.")
        if not 0 <= self.command <= 65535:
            raise ValueError(f"command={self.command} not understood.")
        if self.current not in (0, 1, 2):
            raise ValueError(f"current={self.current} not understood.")
        if self.autocontinue not in (0, 1):
            raise ValueError(f"autocontinue={self.autocontinue} not understood.")
        for name in ("x", "y"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not -(2**31) <= v < 2**31:
                raise ValueError(f"{name}={v!r} not understood (int32 degE7 expected).")
        if self.frame in GLOBAL_FRAMES and (self.x != 0 or self.y != 0):
            if not -900_000_000 <= self.x <= 900_000_000:
                raise ValueError(f"latitude x={self.x} (degE7) not understood.")
            if not -1_800_000_000 <= self.y <= 1_800_000_000:
                raise ValueError(f"longitude y={self.y} (degE7) not understood.")
        if self.mission_type not in (0, 1, 2):
            raise ValueError(f"mission_type={self.mission_type} not understood.")
        for name in ("frame", "command", "mission_type"):
            object.__setattr__(self, name, int(getattr(self, name)))  # plain ints, not enum members
        for name in _FLOAT_FIELDS:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real):  # numpy scalars welcome
                raise ValueError(f"{name}={v!r} not understood (a number expected).")
            # One NaN object for every "not set": records compare and hash by value,
            # and NaN != NaN would otherwise make equal missions unequal.
            object.__setattr__(self, name, math.nan if math.isnan(v) else float(v))
        for name in ("param1", "param2", "param3", "param4", "z"):
            if math.isinf(getattr(self, name)):
                raise ValueError(f"{name}={getattr(self, name)} not understood (NaN means unset; inf is not allowed).")
        if self.frame in GLOBAL_FRAMES and self.command in POSITION_COMMANDS:
            if not math.isfinite(self.z):
                raise ValueError(f"altitude z={self.z} not understood for a position item.")
            if abs(self.z) > MAX_ABS_ALT_M:
                raise ValueError(f"altitude z={self.z} m not understood (beyond {MAX_ABS_ALT_M:g} m).")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MissionItem):
            return NotImplemented
        return _key(self) == _key(other)

    def __hash__(self) -> int:
        return hash(_key(self))

    @property
    def lat_deg(self) -> float:
        """Latitude in degrees (global frames)."""
        return e7_to_deg(self.x)

    @property
    def lon_deg(self) -> float:
        """Longitude in degrees (global frames)."""
        return e7_to_deg(self.y)

    @property
    def has_position(self) -> bool:
        """Whether x/y/z are a position (a global frame and a NAV command that flies there)."""
        return self.frame in GLOBAL_FRAMES and self.command in POSITION_COMMANDS

    def with_seq(self, seq: int) -> MissionItem:
        """A copy with another sequence number."""
        return replace(self, seq=seq)

    def wire_fields(self) -> dict[str, int | float]:
        """The MISSION_ITEM_INT fields (without target ids) as keyword arguments.

        Fits pymavlink's ``mission_item_int_send/_encode``, its message classes and
        MAVSDK's ``mission_raw.MissionItem``, whose field names are the same.
        """
        return {name: getattr(self, name) for name in WIRE_FIELDS}

    @classmethod
    def from_wire(cls, msg: object, **overrides: int | float) -> MissionItem:
        """An item from any object with the MISSION_ITEM_INT field attributes.

        ``overrides`` replace single fields (e.g. a clamped ``current``).
        """
        fields: dict[str, int | float] = {name: getattr(msg, name) for name in WIRE_FIELDS}
        fields.update(overrides)
        return cls(**fields)  # type: ignore[arg-type]


#: The MISSION_ITEM_INT fields of a :class:`MissionItem`, in message order.
WIRE_FIELDS = (
    "seq", "frame", "command", "current", "autocontinue",
    "param1", "param2", "param3", "param4", "x", "y", "z", "mission_type",
)


_FLOAT_FIELDS = ("param1", "param2", "param3", "param4", "z")


def _key(it: MissionItem) -> tuple[object, ...]:
    # NaN params are "not set": equal to each other, so map them to None for comparison.
    def f(v: float) -> float | None:
        return None if math.isnan(v) else v

    return (
        it.seq, it.frame, it.command, it.current, it.autocontinue,
        f(it.param1), f(it.param2), f(it.param3), f(it.param4),
        it.x, it.y, f(it.z), it.mission_type,
    )


#: Commands whose x/y/z are a position to fly to or a point of a shape.
POSITION_COMMANDS = frozenset(
    {
        MavCmd.NAV_WAYPOINT,
        MavCmd.NAV_LOITER_UNLIM,
        MavCmd.NAV_LOITER_TURNS,
        MavCmd.NAV_LOITER_TIME,
        MavCmd.NAV_LAND,
        MavCmd.NAV_TAKEOFF,
        MavCmd.NAV_FENCE_RETURN_POINT,
        MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
        MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        MavCmd.NAV_FENCE_CIRCLE_INCLUSION,
        MavCmd.NAV_FENCE_CIRCLE_EXCLUSION,
        MavCmd.NAV_RALLY_POINT,
    }
)


@dataclass(frozen=True, slots=True, kw_only=True)
class Mission:
    """A complete plan: mission items as they go on the wire, plus fence and rally items.

    ``items`` are in the autopilot's own numbering: for ArduPilot, ``items[0]`` is
    the home slot and DO_JUMP targets count it; for PX4 there is no home slot.

    Args:
        items: mission items (mission_type 0), seq 0..n-1 without gaps.
        fence: fence items (mission_type 1), seq 0..n-1.
        rally: rally items (mission_type 2), seq 0..n-1.
        home_lat_deg: planned home latitude.
        home_lon_deg: planned home longitude.
        home_alt_m: planned home altitude AMSL.
        autopilot: "px4" or "ardupilot": the numbering used by ``items``.
        cruise_speed_m_s: planned cruise speed (for .plan files and DO_CHANGE_SPEED).
        name: a name for files and displays.
    """

    items: tuple[MissionItem, ...]
    fence: tuple[MissionItem, ...] = ()
    rally: tuple[MissionItem, ...] = ()
    home_lat_deg: float = 0.0
    home_lon_deg: float = 0.0
    home_alt_m: float = 0.0
    autopilot: Autopilot = "px4"
    cruise_speed_m_s: float = 5.0
    name: str = "mission"
    target_seqs: dict[str, int] = field(default_factory=dict, compare=False)
    """Optional: target name -> seq of its waypoint (filled by the route builder)."""
    notes: tuple[str, ...] = field(default=(), compare=False)
    """Optional: what the builder changed to keep the mission safe (e.g. capped acceptance radii), one line each."""

    def __post_init__(self) -> None:
        if self.autopilot not in AUTOPILOTS:
            raise ValueError(f"autopilot={self.autopilot!r} not understood.")
        for label, seq_items, mtype in (
            ("items", self.items, MissionType.MISSION),
            ("fence", self.fence, MissionType.FENCE),
            ("rally", self.rally, MissionType.RALLY),
        ):
            for i, it in enumerate(seq_items):
                if it.seq != i:
                    raise ValueError(f"{label}[{i}] has seq {it.seq}; seq must run 0..n-1 without gaps.")
                if it.mission_type != mtype:
                    raise ValueError(f"{label}[{i}] has mission_type {it.mission_type}, expected {int(mtype)}.")
        if not (math.isfinite(self.home_lat_deg) and -90 <= self.home_lat_deg <= 90):
            raise ValueError(f"home_lat_deg={self.home_lat_deg} not understood.")
        if not (math.isfinite(self.home_lon_deg) and -180 <= self.home_lon_deg <= 180):
            raise ValueError(f"home_lon_deg={self.home_lon_deg} not understood.")
