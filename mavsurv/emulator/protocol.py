"""The vehicle side of the MAVLink mission protocol as a pure state machine.

No sockets and no clock of its own: every handler takes ``now_s`` (any
monotonic clock; the emulator passes real time because the clients on the
other side live in real time) and returns the replies to send as small
records (:class:`Request`, :class:`Ack`, :class:`Count`, :class:`Item`,
:class:`Note`).  ``peer`` is an opaque hashable naming the sender; replies
carry it back so the socket layer knows where to send them.

Behaviour (MAVLink devguide, services/mission):

* Upload: MISSION_COUNT -> MISSION_REQUEST_INT (or the legacy MISSION_REQUEST
  when ``legacy_requests``) per item; a missing item is re-requested every
  ``retry_s`` up to ``retries`` times, then the upload is cancelled with
  OPERATION_CANCELLED.  Out-of-order items are dropped and the expected one is
  re-requested.  The stored plan is replaced only when the last item arrived
  and every item was valid, so a failed or cancelled upload keeps the old plan.
* Download: MISSION_REQUEST_LIST -> MISSION_COUNT; every MISSION_REQUEST_INT
  or MISSION_REQUEST is answered with MISSION_ITEM_INT.
* Clear: MISSION_CLEAR_ALL (255 = all types).
* Errors are MISSION_ACK codes: INVALID_SEQUENCE, UNSUPPORTED (command),
  UNSUPPORTED_FRAME, NO_SPACE beyond ``capacity``, DENIED while another peer
  uploads, INVALID for a count of 65535.
* ArduPilot flavour (``home_slot``): seq 0 of an uploaded mission is replaced
  by the home position, and downloads return home at seq 0.
* Storage (``storage``): every item is kept, or refused, as the autopilot does it
  (:mod:`mavsurv.mission.storage`: ArduPilot's 15-byte records, inferred from ``AP_Mission.cpp``,
  ArduCopter's common commands measured, facts §1.6a; PX4's, inferred from ``mavlink_mission.cpp``
  ``format_mavlink_mission_item@002f10c5``); ``"as-sent"`` keeps items exactly as they arrived.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass, field, replace

from mavsurv.mission import storage as store
from mavsurv.mission.items import (
    GLOBAL_FRAMES,
    MavCmd,
    MavFrame,
    MavMissionResult,
    MissionItem,
    MissionType,
)

R = MavMissionResult

#: Commands accepted in a flight plan (acted on, or parsed and ignored as PX4 does).
_NAV = (16, 17, 18, 19, 20, 21, 22, 82, 93)  # waypoint, loiters, RTL, land, takeoff, spline, delay
_CONDITION = (112, 113, 114, 115)
_DO = (177, 178, 179, 183, 184, 189, 195, 197, 200, 201, 203, 205, 206, 207, 214, 600, 601, 1000)
_PAYLOAD = (2000, 2001, 2500, 2501, 3000)  # camera, video, VTOL transition
MISSION_COMMANDS = frozenset(_NAV + _CONDITION + _DO + _PAYLOAD)
#: Commands whose x/y/z are a position (these need a global frame).
_POSITIONAL = frozenset({16, 17, 18, 19, 21, 22, 82, 195, 201, 5000, 5001, 5002, 5003, 5004, 5100})
FENCE_COMMANDS = frozenset({5000, 5001, 5002, 5003, 5004})
RALLY_COMMANDS = frozenset({5100})
_NAV_FRAMES = frozenset(int(f) for f in GLOBAL_FRAMES)
_FENCE_FRAMES = frozenset({0, 3, 5, 6})
UINT16_MAX = 65535
#: MissionServer storage that keeps every item exactly as it arrived (no autopilot's rule).
AS_SENT = "as-sent"
#: Upload re-request period (s) and re-requests before giving up, per flavour (facts §1.3):
#: PX4 re-requests every 250 ms and times out after 5 s (``MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT``,
#: ``MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT``, ``src/modules/mavlink/mavlink_mission.h``); ArduPilot
#: every 1 s and aborts after 8 s (``MissionItemProtocol.h`` ``upload_timeout_ms``).
VEHICLE_TIMERS = {"px4": (0.25, 19), "ardupilot": (1.0, 7)}


@dataclass(frozen=True, slots=True)
class Request:
    """Send MISSION_REQUEST_INT (or MISSION_REQUEST when ``legacy``) for ``seq``."""

    peer: Hashable
    seq: int
    mission_type: int
    legacy: bool = False


@dataclass(frozen=True, slots=True)
class Ack:
    """Send MISSION_ACK with ``result``."""

    peer: Hashable
    result: MavMissionResult
    mission_type: int


@dataclass(frozen=True, slots=True)
class Count:
    """Send MISSION_COUNT."""

    peer: Hashable
    count: int
    mission_type: int


@dataclass(frozen=True, slots=True)
class Item:
    """Send MISSION_ITEM_INT for ``item``."""

    peer: Hashable
    item: MissionItem


@dataclass(frozen=True, slots=True)
class Note:
    """A notable event: STATUSTEXT for clients, a line for the event log."""

    text: str
    severity: int = 6  # MAV_SEVERITY_INFO
    event: str = "note"


@dataclass(frozen=True, slots=True)
class Changed:
    """The stored plan of ``mission_type`` was replaced (upload, clear)."""

    mission_type: int


Reply = Request | Ack | Count | Item | Note | Changed


@dataclass(slots=True)
class _Upload:
    peer: Hashable
    mission_type: int
    count: int
    items: list[MissionItem] = field(default_factory=list)
    last_request_s: float = 0.0
    retries_left: int = 5


def item_from_fields(fields: Mapping[str, float | int], mission_type: int) -> MissionItem | MavMissionResult:
    """Build a :class:`MissionItem` from wire fields, or say which MISSION_ACK result rejects it.

    ``x``/``y`` must already be integers (degE7 for global frames); the socket
    layer converts legacy float MISSION_ITEMs before calling this.
    """
    cmd = int(fields["command"])
    frame = int(fields["frame"])
    x, y = fields["x"], fields["y"]
    if not isinstance(x, int) or not isinstance(y, int):
        return R.MAV_MISSION_INVALID_PARAM5_X if not isinstance(x, int) else R.MAV_MISSION_INVALID_PARAM6_Y
    if frame in _NAV_FRAMES and (x != 0 or y != 0):
        if not -900_000_000 <= x <= 900_000_000:
            return R.MAV_MISSION_INVALID_PARAM5_X
        if not -1_800_000_000 <= y <= 1_800_000_000:
            return R.MAV_MISSION_INVALID_PARAM6_Y
    allowed = {0: MISSION_COMMANDS, 1: FENCE_COMMANDS, 2: RALLY_COMMANDS}[mission_type]
    if cmd not in allowed:
        return R.MAV_MISSION_UNSUPPORTED
    if cmd in _POSITIONAL:
        frames = _NAV_FRAMES if mission_type == 0 else _FENCE_FRAMES
        if frame not in frames:
            return R.MAV_MISSION_UNSUPPORTED_FRAME
    elif frame not in _NAV_FRAMES and frame != MavFrame.MISSION:
        return R.MAV_MISSION_UNSUPPORTED_FRAME
    if not math.isfinite(float(fields["z"])) and cmd in _POSITIONAL:
        return R.MAV_MISSION_INVALID_PARAM7
    current = int(fields.get("current", 0))
    try:
        return MissionItem(
            seq=int(fields["seq"]),
            frame=frame,
            command=cmd,
            current=current if current in (0, 1, 2) else 0,
            autocontinue=1 if int(fields.get("autocontinue", 1)) else 0,
            param1=float(fields["param1"]),
            param2=float(fields["param2"]),
            param3=float(fields["param3"]),
            param4=float(fields["param4"]),
            x=x,
            y=y,
            z=float(fields["z"]),
            mission_type=mission_type,
        )
    except ValueError:
        return R.MAV_MISSION_INVALID


class MissionServer:
    """Mission, fence and rally storage with the upload/download state machine.

    Args:
        capacity: most items accepted per plan type (larger counts get NO_SPACE).
        legacy_requests: request items with MISSION_REQUEST (ArduPilot) instead of _INT.
        home_slot: ArduPilot numbering: seq 0 of the mission is the home position.
        retry_s: re-request a missing item after this long.
        retries: re-requests before the upload is cancelled.
        busy_until_s: answer uploads with NO_SPACE until this time (ArduPilot's start-up).
        storage: whose item storage to play: "ardupilot" (lossy packing), "px4", or "as-sent"
            (:data:`AS_SENT`: every item kept exactly as it arrived).
    """

    def __init__(
        self,
        *,
        capacity: int = 1000,
        legacy_requests: bool = False,
        home_slot: bool = False,
        retry_s: float = 0.25,
        retries: int = 5,
        busy_until_s: float = 0.0,
        storage: str = "px4",
    ) -> None:
        if not 1 <= capacity < UINT16_MAX:
            raise ValueError(f"capacity={capacity} not understood.")
        self.capacity = capacity
        self.legacy_requests = legacy_requests
        self.home_slot = home_slot
        self.retry_s = retry_s
        self.retries = retries
        self.busy_until_s = busy_until_s
        self.storage = storage
        #: Real seconds (``now_s`` clock) at which the mission was last replaced by an upload.
        self.mission_stored_s = -math.inf
        #: A fault hook: applied to every uploaded item list before it is stored (see emulator/storage.py).
        self.store_fault: Callable[[tuple[MissionItem, ...]], tuple[MissionItem, ...]] | None = None
        self._plans: dict[int, tuple[MissionItem, ...]] = {0: (), 1: (), 2: ()}
        self._upload: _Upload | None = None
        # (peer, mission_type, count) of the last accepted upload: a repeated last
        # item from that peer means our ACCEPTED was lost, so we ACK again.
        self._last_done: tuple[Hashable, int, int] | None = None
        self._home = MissionItem(seq=0, frame=MavFrame.GLOBAL_INT)

    # ---------------------------------------------------------------- state
    def plan(self, mission_type: int = 0) -> tuple[MissionItem, ...]:
        """The stored items of one plan type (ArduPilot: home at seq 0)."""
        items = self._plans.get(mission_type, ())
        if mission_type == 0 and self.home_slot:
            return (self._home, *items[1:])
        return items

    def set_home(self, item: MissionItem) -> None:
        """The home item returned at seq 0 in ArduPilot flavour."""
        home = replace(item, seq=0, mission_type=0, current=0)
        self._home = home if self.storage == AS_SENT else store.stored_item(home, self.storage)

    def _keep(self, item: MissionItem) -> MissionItem | MavMissionResult:
        """What the vehicle stores of an uploaded item, or the MISSION_ACK error refusing it."""
        if self.storage == AS_SENT:
            return item
        return store.check_item(item, self.storage) or store.stored_item(item, self.storage)

    def tamper(self, mission_type: int, items: tuple[MissionItem, ...]) -> None:
        """Replace the stored items behind the protocol's back (a fault hook: corrupted storage)."""
        self._plans[mission_type] = tuple(items)

    @property
    def uploading(self) -> bool:
        """Whether an upload is in progress."""
        return self._upload is not None

    # ------------------------------------------------------------- handlers
    def on_count(self, peer: Hashable, count: int, mission_type: int, now_s: float) -> list[Reply]:
        """MISSION_COUNT: start an upload (count 0 clears)."""
        if mission_type not in (0, 1, 2):
            return [Ack(peer, R.MAV_MISSION_UNSUPPORTED, mission_type)]
        up = self._upload
        if up is not None and up.peer != peer:
            return [Ack(peer, R.MAV_MISSION_DENIED, mission_type), Note("upload denied: another upload runs", 4)]
        if now_s < self.busy_until_s:
            return [Ack(peer, R.MAV_MISSION_NO_SPACE, mission_type), Note("mission storage not ready", 4)]
        if count >= UINT16_MAX or count < 0:
            self._upload = None
            return [Ack(peer, R.MAV_MISSION_INVALID, mission_type), Note(f"upload rejected: count {count}", 4)]
        if count > self.capacity:
            self._upload = None
            return [
                Ack(peer, R.MAV_MISSION_NO_SPACE, mission_type),
                Note(f"upload rejected: {count} items > capacity {self.capacity}", 4),
            ]
        if count == 0:
            self._upload = None
            self._plans[mission_type] = ()
            self._last_done = None
            return [Ack(peer, R.MAV_MISSION_ACCEPTED, mission_type), Changed(mission_type)]
        self._upload = _Upload(peer, mission_type, count, last_request_s=now_s, retries_left=self.retries)
        self._last_done = None
        return [self._request(0)]

    def on_item(
        self, peer: Hashable, fields: Mapping[str, float | int], mission_type: int, now_s: float
    ) -> list[Reply]:
        """MISSION_ITEM_INT (or legacy MISSION_ITEM converted to integer x/y)."""
        seq = int(fields["seq"])
        up = self._upload
        if up is None or up.peer != peer or up.mission_type != mission_type:
            done = self._last_done
            if up is None and done is not None and done == (peer, mission_type, seq + 1):
                return [Ack(peer, R.MAV_MISSION_ACCEPTED, mission_type)]
            return []  # a stray item: nothing is being uploaded from this peer
        expected = len(up.items)
        if seq >= up.count:
            self._upload = None
            return [
                Ack(peer, R.MAV_MISSION_INVALID_SEQUENCE, mission_type),
                Note(f"upload failed: seq {seq} out of range", 4),
            ]
        if seq < expected:
            return []  # a duplicate of an item we already have
        if seq > expected:
            up.last_request_s = now_s
            return [self._request(expected)]
        if self.home_slot and mission_type == 0 and seq == 0:
            got: MissionItem | MavMissionResult = self._home  # overwritten by home, as ArduPilot does
        else:
            got = item_from_fields(fields, mission_type)
            if isinstance(got, MissionItem):
                got = self._keep(got)
        if isinstance(got, MavMissionResult):
            self._upload = None
            return [
                Ack(peer, got, mission_type),
                Note(f"upload failed: item {seq}: {got.name.removeprefix('MAV_MISSION_')}", 4),
            ]
        up.items.append(replace(got, seq=seq, mission_type=mission_type))
        up.retries_left = self.retries
        up.last_request_s = now_s
        if len(up.items) < up.count:
            return [self._request(len(up.items))]
        stored = tuple(up.items)
        if self.store_fault is not None and mission_type == 0:
            stored = tuple(replace(it, seq=i) for i, it in enumerate(self.store_fault(stored)))
        self._plans[mission_type] = stored
        self._upload = None
        self._last_done = (peer, mission_type, up.count)
        if mission_type == 0:
            self.mission_stored_s = now_s
        return [
            Ack(peer, R.MAV_MISSION_ACCEPTED, mission_type),
            Changed(mission_type),
            Note(f"{_TYPE_NAMES[mission_type]} uploaded: {up.count} items", 6, "uploaded"),
        ]

    def on_request_list(self, peer: Hashable, mission_type: int) -> list[Reply]:
        """MISSION_REQUEST_LIST: start a download."""
        if mission_type not in (0, 1, 2):
            return [Ack(peer, R.MAV_MISSION_UNSUPPORTED, mission_type)]
        if self._upload is not None and self._upload.mission_type == mission_type:
            return [Ack(peer, R.MAV_MISSION_DENIED, mission_type)]
        return [Count(peer, len(self.plan(mission_type)), mission_type)]

    def on_request(self, peer: Hashable, seq: int, mission_type: int) -> list[Reply]:
        """MISSION_REQUEST_INT or MISSION_REQUEST during a download."""
        up = self._upload
        if up is not None and up.peer == peer and up.mission_type == mission_type:
            return []  # our own request echoed by a confused peer; ignore
        if mission_type not in (0, 1, 2):
            return [Ack(peer, R.MAV_MISSION_UNSUPPORTED, mission_type)]
        items = self.plan(mission_type)
        if not 0 <= seq < len(items):
            return [Ack(peer, R.MAV_MISSION_INVALID_SEQUENCE, mission_type)]
        return [Item(peer, items[seq])]

    def on_clear(self, peer: Hashable, mission_type: int) -> list[Reply]:
        """MISSION_CLEAR_ALL (255 clears every type)."""
        if mission_type not in (0, 1, 2, 255):
            return [Ack(peer, R.MAV_MISSION_UNSUPPORTED, mission_type)]
        up = self._upload
        if up is not None and up.peer != peer:
            return [Ack(peer, R.MAV_MISSION_DENIED, mission_type)]
        self._upload = None
        self._last_done = None
        types = (0, 1, 2) if mission_type == MissionType.ALL else (mission_type,)
        out: list[Reply] = [Ack(peer, R.MAV_MISSION_ACCEPTED, mission_type)]
        for t in types:
            self._plans[t] = ()
            out.append(Changed(t))
        return out

    def on_ack(self, peer: Hashable, result: int, mission_type: int) -> list[Reply]:
        """MISSION_ACK from the ground: an error (e.g. OPERATION_CANCELLED) ends our upload."""
        up = self._upload
        if up is not None and up.peer == peer and up.mission_type == mission_type and result != 0:
            self._upload = None
            return [Note(f"upload cancelled by ground station ({result})", 4, "upload_cancelled")]
        return []

    def tick(self, now_s: float) -> list[Reply]:
        """Re-request a missing item, or give up after ``retries`` re-requests."""
        up = self._upload
        if up is None or now_s - up.last_request_s < self.retry_s:
            return []
        if up.retries_left <= 0:
            self._upload = None
            return [
                Ack(up.peer, R.MAV_MISSION_OPERATION_CANCELLED, up.mission_type),
                Note(f"upload timed out waiting for item {len(up.items)}", 4, "upload_timeout"),
            ]
        up.retries_left -= 1
        up.last_request_s = now_s
        return [self._request(len(up.items))]

    def _request(self, seq: int) -> Request:
        up = self._upload
        assert up is not None
        return Request(up.peer, seq, up.mission_type, self.legacy_requests)


_TYPE_NAMES = {0: "mission", 1: "fence", 2: "rally"}

__all__ = [
    "Ack",
    "Changed",
    "Count",
    "Item",
    "MavCmd",
    "MissionServer",
    "Note",
    "Reply",
    "Request",
    "item_from_fields",
]
