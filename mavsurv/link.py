"""A synchronous MAVLink mission link to one vehicle (pymavlink, MAVLink 2).

``VehicleLink.connect(url)`` waits for the vehicle's HEARTBEAT; then
:meth:`~VehicleLink.upload`, :meth:`~VehicleLink.download`, :meth:`~VehicleLink.clear`
and :meth:`~VehicleLink.start` speak the MAVLink mission and command protocols:

* every mission message carries ``mission_type`` (mission 0, fence 1, rally 2);
* items go out as MISSION_ITEM_INT, whether the vehicle asks with
  MISSION_REQUEST_INT or the legacy MISSION_REQUEST (ArduPilot asks with the latter);
* timeouts and retries follow the devguide: 1.5 s for a transaction step, 250 ms per
  item, 5 retries (:class:`LinkParams`); the retry budget restarts whenever the
  transfer makes progress, and running out of it raises :class:`~mavsurv.errors.LinkTimeout`
  — a link lost mid-upload is never reported as success;
* MAV_MISSION_NO_SPACE in answer to MISSION_COUNT is retried for ``ready_timeout_s``
  (ArduPilot SITL answers it while its storage is not ready in its first seconds),
  then raised as :class:`~mavsurv.errors.MissionRejected` naming the result.

We are a ground station (sysid 255, MAV_COMP_ID_MISSIONPLANNER 190) and send our
own HEARTBEAT once a second, which also makes a ``udpout:`` peer learn our address.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

from mavsurv import _mission_frames as frames
from mavsurv._mavlink import mavlink, mavutil
from mavsurv.address import Address, parse_url
from mavsurv.errors import CommandRejected, LinkError, LinkTimeout, MissionRejected, VerifyError
from mavsurv.link_pump import MessagePump
from mavsurv.link_verify import mission_differences
from mavsurv.mission import GLOBAL_FRAMES, MavCmd, MavMissionResult, Mission, MissionItem, MissionType, deg_to_e7

log = logging.getLogger(__name__)

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = 190  # MAV_COMP_ID_MISSIONPLANNER
AUTOPILOT_NAMES = {12: "px4", 3: "ardupilot"}  # HEARTBEAT.autopilot (MAV_AUTOPILOT)
_TYPE_LABEL = {0: "mission", 1: "fence", 2: "rally", 255: "all"}
_REQUESTS = frozenset({"MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"})
_COPTER_GUIDED = 4
_PX4_AUTO, _PX4_AUTO_MISSION = 4, 4
_MSG_HOME_POSITION = 242
_CMD_GET_HOME_POSITION = 410  # MAV_CMD_GET_HOME_POSITION, deprecated for REQUEST_MESSAGE(242) but still answered
HOME_TIMEOUT_S = 2.0
"""How long :meth:`VehicleLink.download` waits for the vehicle's HOME_POSITION."""

ProgressFn = Callable[[int, int], None]
StatusFn = Callable[[str], None]


@dataclass(frozen=True, slots=True, kw_only=True)
class LinkParams:
    """Timeouts and retries of the mission protocol (devguide defaults).

    Args:
        timeout_s: wait for a transaction step (MISSION_COUNT -> first request, final ACK, COMMAND_ACK).
        item_timeout_s: wait for the next item request (upload) or item (download).
        retries: re-sends of one message before giving up.
        ready_timeout_s: how long MAV_MISSION_NO_SPACE at the start of an upload is retried.
        heartbeat_period_s: our own GCS HEARTBEAT period.
    """

    timeout_s: float = 1.5
    item_timeout_s: float = 0.25
    retries: int = 5
    ready_timeout_s: float = 10.0
    heartbeat_period_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("timeout_s", "item_timeout_s", "heartbeat_period_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v} not understood.")
        if not (math.isfinite(self.ready_timeout_s) and self.ready_timeout_s >= 0):
            raise ValueError(f"ready_timeout_s={self.ready_timeout_s} not understood.")
        if self.retries < 0:
            raise ValueError(f"retries={self.retries} not understood.")


@dataclass(frozen=True, slots=True, kw_only=True)
class UploadResult:
    """What an upload did.

    Args:
        counts: items uploaded per type label ("mission", "fence", "rally").
        verified: the read-back matched.
        acknowledged: the vehicle's final MISSION_ACK(ACCEPTED) was received for every type.
        elapsed_s: wall time of the transfer (and verification).
    """

    counts: dict[str, int]
    verified: bool
    acknowledged: bool
    elapsed_s: float

    def summary(self) -> str:
        """One line, e.g. ``24 mission + 5 fence items, verified, 0.31 s``."""
        parts = " + ".join(f"{n} {label}" for label, n in self.counts.items())
        state = "verified" if self.verified else "acknowledged, not verified"
        return f"{parts} items, {state}, {self.elapsed_s:.2f} s"


def result_name(code: int) -> str:
    """MAV_MISSION_RESULT code -> name (``MAV_MISSION_NO_SPACE``)."""
    try:
        return MavMissionResult(code).name
    except ValueError:
        return f"MAV_MISSION_RESULT {code}"


def mav_result_name(code: int) -> str:
    """MAV_RESULT code -> name (``MAV_RESULT_DENIED``)."""
    entry = mavlink.enums["MAV_RESULT"].get(code)
    return entry.name if entry is not None else f"MAV_RESULT {code}"


def item_from_msg(msg: Any) -> MissionItem:
    """A MISSION_ITEM_INT (or legacy float MISSION_ITEM) message -> MissionItem."""
    x, y = msg.x, msg.y
    if msg.get_type() == "MISSION_ITEM":
        if msg.frame in GLOBAL_FRAMES:
            x, y = deg_to_e7(x), deg_to_e7(y)
        else:
            x, y = round(x), round(y)
    try:
        return MissionItem.from_wire(
            msg, current=min(int(msg.current), 1), autocontinue=min(int(msg.autocontinue), 1),
            x=int(x), y=int(y),
        )
    except ValueError as exc:
        raise LinkError(f"vehicle sent an unusable item {msg.seq}: {exc}") from None


class VehicleLink(MessagePump):
    """A connected vehicle.  Use :meth:`connect`; close with :meth:`close` or ``with``.

    Besides the :class:`~mavsurv.link_pump.MessagePump` attributes (address,
    target_system/component, armed, statustexts, ...):

    Attributes:
        autopilot: "px4", "ardupilot" or "generic" (from HEARTBEAT.autopilot).
        params: protocol timeouts and retries.
    """

    def __init__(self, conn: Any, address: str, params: LinkParams) -> None:
        super().__init__(conn, address, params.heartbeat_period_s)
        self.params = params
        self.autopilot = "generic"
        self.autopilot_id = 0

    # -- connection -------------------------------------------------------------
    @classmethod
    def connect(
        cls,
        url: str | Address,
        *,
        timeout_s: float = 10.0,
        params: LinkParams | None = None,
        source_system: int = GCS_SYSTEM_ID,
        source_component: int = GCS_COMPONENT_ID,
    ) -> VehicleLink:
        """Open the link and wait for the vehicle's HEARTBEAT.

        Args:
            url: ``udpout:HOST:PORT``, ``udpin:HOST:PORT``, ``tcp:HOST:PORT`` or an :class:`Address`.
            timeout_s: how long to wait for a vehicle HEARTBEAT.
            params: protocol timeouts and retries.
            source_system: our sysid.
            source_component: our compid.

        Raises:
            AddressError: the URL is malformed.
            LinkError: the port cannot be opened or connected.
            LinkTimeout: no vehicle HEARTBEAT within ``timeout_s`` (message names the address).
        """
        addr = url if isinstance(url, Address) else parse_url(url)
        try:
            conn = mavutil.mavlink_connection(
                addr.url, source_system=source_system, source_component=source_component,
                retries=1, autoreconnect=False,
            )
        except OSError as exc:
            raise LinkError(f"cannot open {addr}: {exc.strerror or exc}") from None
        link = cls(conn, str(addr), params or LinkParams())
        try:
            link._wait_vehicle(timeout_s)
        except BaseException:
            link.close()
            raise
        return link

    def __enter__(self) -> VehicleLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _wait_vehicle(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while True:
            msg = self._recv(deadline, frozenset({"HEARTBEAT"}))
            if msg is None:
                raise LinkTimeout("heartbeat", self.address, detail=f"no vehicle HEARTBEAT in {timeout_s:g} s")
            # Skip other ground stations, cameras etc.: only an autopilot carries a mission.
            if msg.type == mavlink.MAV_TYPE_GCS or msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
                continue
            self.target_system = msg.get_srcSystem()
            self.target_component = msg.get_srcComponent()
            self.autopilot_id = msg.autopilot
            self.autopilot = AUTOPILOT_NAMES.get(msg.autopilot, "generic")
            self._note_heartbeat(msg)
            self._conn.target_system = self.target_system
            self._conn.target_component = self.target_component
            return

    def _encode_item(self, it: MissionItem) -> Any:
        return self._conn.mav.mission_item_int_encode(**self._ids(), **it.wire_fields())

    def _upload_items(
        self, items: Sequence[MissionItem], mission_type: int, progress: Callable[[int], None]
    ) -> bool:
        """One upload transaction; returns whether the final ACK arrived (False: all items sent, ACK lost)."""
        p = self.params
        op = f"{_TYPE_LABEL[mission_type]} upload"
        count = len(items)
        # Encoded up front, so answering a request is one frame + one send.
        if self._fast:
            payloads = [frames.item_payload(it, self.target_system, self.target_component) for it in items]
            framer, write = self._framer, self._conn.write

            def send_item(seq: int) -> None:
                write(framer.frame(frames.MSG_MISSION_ITEM_INT, payloads[seq]))
        else:
            encoded = [self._encode_item(it) for it in items]

            def send_item(seq: int) -> None:
                self._conn.mav.send(encoded[seq])
        self._drain()
        began = time.monotonic()

        def send_count() -> None:
            self._conn.mav.mission_count_send(**self._ids(), count=count, mission_type=mission_type)

        send_count()
        requested: int | None = None  # the seq last asked for
        highest = -1  # the highest seq sent
        retries = p.retries
        deadline = time.monotonic() + p.timeout_s
        next_reply = self._next_request_fast if self._fast and self._slice_s else self._recv
        while True:
            msg = next_reply(deadline, _REQUESTS)
            now = time.monotonic()
            if msg is None:
                if retries == 0:
                    if count and highest == count - 1:
                        return False
                    raise LinkTimeout(op, self.address, seq=requested,
                                      detail="the vehicle stopped answering" if requested is not None
                                      else "no item request after MISSION_COUNT")
                retries -= 1
                log.debug("%s: timeout waiting after item %s; re-sending", op, requested)
                if requested is None:
                    send_count()
                    deadline = now + p.timeout_s
                else:
                    send_item(requested)
                    deadline = now + (p.timeout_s if requested == count - 1 else p.item_timeout_s)
                continue
            if msg.mission_type != mission_type:
                continue
            if msg.get_type() == "MISSION_ACK":
                if msg.type == MavMissionResult.MAV_MISSION_ACCEPTED:
                    if count == 0 or highest == count - 1:
                        return True
                    continue  # a stale ACK of an earlier transaction
                if (msg.type == MavMissionResult.MAV_MISSION_NO_SPACE and requested is None
                        and now - began < p.ready_timeout_s):
                    # ArduPilot SITL is not ready for missions in its first seconds: wait, ask again.
                    self._recv(now + 0.5, frozenset())
                    self._drain()
                    send_count()
                    retries = p.retries
                    deadline = time.monotonic() + p.timeout_s
                    continue
                raise MissionRejected(result_name(msg.type), op,
                                      detail=f"at item {requested}" if requested is not None else "")
            seq = msg.seq
            if not 0 <= seq < count:
                continue  # a request left over from an earlier, longer upload
            send_item(seq)
            requested = seq
            if seq > highest:
                highest = seq
                progress(seq + 1)
            retries = p.retries
            deadline = now + (p.timeout_s if seq == count - 1 else p.item_timeout_s)

    def _download_items(self, mission_type: int, progress: Callable[[int, int], None] | None) -> list[MissionItem]:
        p = self.params
        op = f"{_TYPE_LABEL[mission_type]} download"
        self._drain()
        retries = p.retries
        self._conn.mav.mission_request_list_send(**self._ids(), mission_type=mission_type)
        deadline = time.monotonic() + p.timeout_s
        while True:
            msg = self._recv(deadline, frozenset({"MISSION_COUNT", "MISSION_ACK"}))
            if msg is None:
                if retries == 0:
                    raise LinkTimeout(op, self.address, detail="no MISSION_COUNT")
                retries -= 1
                log.debug("%s: timeout waiting for MISSION_COUNT; re-sending the request", op)
                self._conn.mav.mission_request_list_send(**self._ids(), mission_type=mission_type)
                deadline = time.monotonic() + p.timeout_s
                continue
            if msg.mission_type != mission_type:
                continue
            if msg.get_type() == "MISSION_ACK":
                if msg.type != MavMissionResult.MAV_MISSION_ACCEPTED:
                    raise MissionRejected(result_name(msg.type), op)
                continue
            count = msg.count
            break
        items: list[MissionItem] = []
        want = frozenset({"MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK"})
        while len(items) < count:
            seq = len(items)
            retries = p.retries
            self._conn.mav.mission_request_int_send(**self._ids(), seq=seq, mission_type=mission_type)
            deadline = time.monotonic() + p.item_timeout_s
            while True:
                msg = self._recv(deadline, want)
                if msg is None:
                    if retries == 0:
                        raise LinkTimeout(op, self.address, seq=seq, detail="the vehicle stopped answering")
                    retries -= 1
                    log.debug("%s: timeout waiting for item %d; re-requesting", op, seq)
                    self._conn.mav.mission_request_int_send(**self._ids(), seq=seq, mission_type=mission_type)
                    deadline = time.monotonic() + p.item_timeout_s
                    continue
                if msg.mission_type != mission_type:
                    continue
                if msg.get_type() == "MISSION_ACK":
                    if msg.type != MavMissionResult.MAV_MISSION_ACCEPTED:
                        raise MissionRejected(result_name(msg.type), op, detail=f"at item {seq}")
                    continue
                if msg.seq == seq:
                    items.append(item_from_msg(msg))
                    if progress is not None:
                        progress(len(items), count)
                    break
        self._conn.mav.mission_ack_send(
            **self._ids(), type=MavMissionResult.MAV_MISSION_ACCEPTED, mission_type=mission_type
        )
        return items

    def upload(
        self,
        mission: Mission,
        *,
        fence: bool = False,
        verify: bool = True,
        progress: ProgressFn | None = None,
    ) -> UploadResult:
        """Upload a mission (and its fence and rally points when ``fence``), then verify it by download.

        Args:
            mission: items in the vehicle's numbering (ArduPilot: home slot at seq 0).
            fence: also upload ``mission.fence`` and ``mission.rally``.
            verify: download and compare; without it, success means the vehicle ACKed.
            progress: ``progress(done, total)`` over all items sent (and read back).

        Raises:
            LinkTimeout: the vehicle stopped answering (never a silent success).
            MissionRejected: the vehicle answered with an error MAV_MISSION_RESULT.
            VerifyError: the read-back differs.
        """
        t0 = time.monotonic()
        parts: list[tuple[int, Sequence[MissionItem]]] = [(MissionType.MISSION, mission.items)]
        if fence:
            parts += [(MissionType.FENCE, mission.fence), (MissionType.RALLY, mission.rally)]
            parts = [parts[0]] + [(t, its) for t, its in parts[1:] if its]
        total = sum(len(its) for _, its in parts) * (2 if verify else 1)
        done = 0

        def report(n: int) -> None:
            if progress is not None:
                progress(done + n, total)

        def report_down(n: int, _count: int) -> None:
            report(n)

        acked = True
        for mtype, its in parts:
            acked &= self._upload_items(its, mtype, report)
            done += len(its)
        if not acked and not verify:
            raise LinkTimeout("upload", self.address, detail="all items sent but no MISSION_ACK; not verified")
        if verify:
            ardupilot = uses_home_slot(self.autopilot, mission)
            for mtype, its in parts:
                got = self._download_items(mtype, report_down)
                diffs = mission_differences(its, got, home_slot=ardupilot and mtype == MissionType.MISSION,
                                            ardupilot=ardupilot)
                if diffs:
                    more = f" (+{len(diffs) - 1} more)" if len(diffs) > 1 else ""
                    raise VerifyError(f"{_TYPE_LABEL[mtype]} read back from {self.address} differs: {diffs[0]}{more}")
                done += len(its)
        return UploadResult(
            counts={_TYPE_LABEL[t]: len(its) for t, its in parts}, verified=verify,
            acknowledged=acked, elapsed_s=time.monotonic() - t0,
        )

    def download_items(self, mission_type: int = MissionType.MISSION,
                       progress: ProgressFn | None = None) -> tuple[MissionItem, ...]:
        """Download the items of one mission type as the vehicle numbers them."""
        return tuple(self._download_items(int(mission_type), progress))

    def download(self, *, fence: bool = False, progress: ProgressFn | None = None,
                 home_timeout_s: float = HOME_TIMEOUT_S) -> Mission:
        """Download the mission (and fence and rally points when ``fence``) as a :class:`Mission`.

        The home position is a HOME_POSITION the vehicle sends now (asked for, see
        :meth:`home_position`); without one, ArduPilot's home item at seq 0.

        Raises:
            LinkError: the vehicle gave no home position and the mission has no home item
                (rather than recording a made-up home).
        """
        items = self.download_items(MissionType.MISSION, progress)
        fence_items: tuple[MissionItem, ...] = ()
        rally_items: tuple[MissionItem, ...] = ()
        if fence:
            fence_items = self.download_items(MissionType.FENCE)
            rally_items = self.download_items(MissionType.RALLY)
        autopilot = "ardupilot" if self.autopilot == "ardupilot" else "px4"
        home = self.home_position(timeout_s=home_timeout_s)
        if home is None and autopilot == "ardupilot" and items and items[0].has_position:
            home = (items[0].lat_deg, items[0].lon_deg, items[0].z)
        if home is None:
            raise LinkTimeout("home position", self.address, detail=(
                f"the vehicle sent no HOME_POSITION in {home_timeout_s:g} s (asked with MAV_CMD_REQUEST_MESSAGE "
                "and MAV_CMD_GET_HOME_POSITION; has it a GPS fix?), so its home is unknown"))
        return Mission(items=items, fence=fence_items, rally=rally_items, home_lat_deg=home[0],
                       home_lon_deg=home[1], home_alt_m=home[2], autopilot=autopilot)  # type: ignore[arg-type]

    def home_position(self, *, timeout_s: float = HOME_TIMEOUT_S) -> tuple[float, float, float] | None:
        """The vehicle's home ``(lat_deg, lon_deg, alt_m AMSL)`` from a HOME_POSITION received now, else None.

        Asks with MAV_CMD_REQUEST_MESSAGE(242); if that is refused, or nothing came in
        half of ``timeout_s``, with the legacy MAV_CMD_GET_HOME_POSITION as well.  A
        streamed HOME_POSITION arriving meanwhile counts too.  An earlier one is not
        trusted: home moves when the vehicle arms.
        """
        before = self._latest.get("HOME_POSITION")
        began = time.monotonic()
        deadline = began + timeout_s
        legacy_at = began + timeout_s / 2
        self._send_command(MavCmd.REQUEST_MESSAGE, [float(_MSG_HOME_POSITION)])
        legacy_sent = False
        while True:
            hp = self._latest.get("HOME_POSITION")
            if hp is not None and hp is not before and (hp.latitude, hp.longitude) != (0, 0):
                return hp.latitude / 1e7, hp.longitude / 1e7, hp.altitude / 1000.0
            wait_until = deadline if legacy_sent else min(deadline, legacy_at)
            msg = self._recv(wait_until, frozenset({"HOME_POSITION", "COMMAND_ACK"}))
            if msg is None:
                if time.monotonic() >= deadline:
                    return None
            elif msg.get_type() == "HOME_POSITION" or (
                    msg.command == MavCmd.REQUEST_MESSAGE
                    and msg.result in (mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_IN_PROGRESS)):
                continue
            elif msg.command != MavCmd.REQUEST_MESSAGE:
                continue  # an ACK of something else (or of the legacy command)
            if not legacy_sent:
                legacy_sent = True
                self._send_command(_CMD_GET_HOME_POSITION, [])

    def clear(self, mission_type: int = MissionType.ALL) -> None:
        """Clear the vehicle's mission (MISSION_CLEAR_ALL; default: mission, fence and rally)."""
        p = self.params
        op = f"{_TYPE_LABEL[int(mission_type)]} clear"
        self._drain()
        for _attempt in range(p.retries + 1):
            self._conn.mav.mission_clear_all_send(**self._ids(), mission_type=int(mission_type))
            deadline = time.monotonic() + p.timeout_s
            while (msg := self._recv(deadline, frozenset({"MISSION_ACK"}))) is not None:
                if msg.mission_type not in (int(mission_type), 0) and int(mission_type) != 255:
                    continue
                if msg.type == MavMissionResult.MAV_MISSION_ACCEPTED:
                    return
                raise MissionRejected(result_name(msg.type), op)
        raise LinkTimeout(op, self.address, detail="no MISSION_ACK")

    # -- commands ---------------------------------------------------------------
    def command(self, command: int, params: Sequence[float] = (), *, timeout_s: float | None = None) -> int:
        """Send COMMAND_LONG (re-sent with rising confirmation) and return the MAV_RESULT code.

        Raises:
            LinkTimeout: no COMMAND_ACK after the retries.
        """
        wait_s = self.params.timeout_s if timeout_s is None else timeout_s
        for attempt in range(self.params.retries + 1):
            self._send_command(command, params, confirmation=attempt)
            deadline = time.monotonic() + wait_s
            while (msg := self._recv(deadline, frozenset({"COMMAND_ACK"}))) is not None:
                if msg.command != int(command):
                    continue
                if msg.result == mavlink.MAV_RESULT_IN_PROGRESS:
                    deadline = time.monotonic() + wait_s
                    continue
                return int(msg.result)
        raise LinkTimeout(_command_label(command), self.address, detail="no COMMAND_ACK")

    def _send_command(self, command: int, params: Sequence[float], *, confirmation: int = 0) -> None:
        """One COMMAND_LONG (params beyond those given are 0)."""
        p7 = list(params) + [0.0] * (7 - len(params))
        self._conn.mav.command_long_send(
            **self._ids(), command=int(command), confirmation=min(confirmation, 255),
            param1=p7[0], param2=p7[1], param3=p7[2], param4=p7[3], param5=p7[4], param6=p7[5], param7=p7[6],
        )

    def _command_ok(self, command: int, params: Sequence[float], label: str) -> None:
        res = self.command(command, params)
        if res != mavlink.MAV_RESULT_ACCEPTED:
            raise CommandRejected(label, mav_result_name(res), self._last_status())

    def _last_status(self) -> str:
        return self.statustexts[-1] if self.statustexts else ""

    def arm(self, *, timeout_s: float = 60.0, status: StatusFn | None = None) -> None:
        """Arm, retrying while the vehicle refuses (pre-arm checks not passed yet) until ``timeout_s``.

        Each refusal reports the vehicle's latest STATUSTEXT through ``status``.

        Raises:
            CommandRejected: still refused at the deadline (with the vehicle's last reason).
        """
        deadline = time.monotonic() + timeout_s
        self.statustexts.clear()
        while True:
            res = self.command(MavCmd.COMPONENT_ARM_DISARM, [1.0])
            if res == mavlink.MAV_RESULT_ACCEPTED:
                return
            retry = res in (mavlink.MAV_RESULT_DENIED, mavlink.MAV_RESULT_TEMPORARILY_REJECTED,
                            mavlink.MAV_RESULT_FAILED) and time.monotonic() + 1.0 <= deadline
            # The vehicle's STATUSTEXT with the reason usually follows its COMMAND_ACK.
            self._recv(time.monotonic() + (1.0 if retry else 0.3), frozenset())
            reason = self._last_status()
            if not retry:
                raise CommandRejected("arm", mav_result_name(res), reason or f"gave up after {timeout_s:g} s")
            if status is not None:
                status(f"arming refused ({mav_result_name(res)}){': ' + reason if reason else ''}; retrying")

    def start(self, *, arm_timeout_s: float = 60.0, status: StatusFn | None = None) -> None:
        """Arm and start the uploaded mission the way the autopilot needs it.

        ArduCopter: GUIDED, arm, MISSION_START (which switches to AUTO).
        PX4: arm, MISSION_START; if that is refused, DO_SET_MODE AUTO/MISSION (4/4).
        """
        flag = float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
        if self.autopilot == "ardupilot":
            self._command_ok(MavCmd.DO_SET_MODE, [flag, float(_COPTER_GUIDED)], "set mode GUIDED")
            self.arm(timeout_s=arm_timeout_s, status=status)
            self._command_ok(MavCmd.MISSION_START, [0.0, 0.0], "MISSION_START")
            return
        self.arm(timeout_s=arm_timeout_s, status=status)
        res = self.command(MavCmd.MISSION_START, [0.0, 0.0])
        if res == mavlink.MAV_RESULT_ACCEPTED:
            return
        if self.autopilot == "px4":
            self._command_ok(MavCmd.DO_SET_MODE, [flag, float(_PX4_AUTO), float(_PX4_AUTO_MISSION)],
                             "set mode AUTO.MISSION")
            return
        raise CommandRejected("MISSION_START", mav_result_name(res), self._last_status())

    def set_message_interval(self, message_id: int, interval_s: float) -> int:
        """Ask for a message stream (MAV_CMD_SET_MESSAGE_INTERVAL); returns the MAV_RESULT code."""
        return self.command(MavCmd.SET_MESSAGE_INTERVAL, [float(message_id), interval_s * 1e6])


def uses_home_slot(vehicle_autopilot: str, mission: Mission) -> bool:
    """Whether seq 0 is the vehicle's home slot: an ArduPilot vehicle, or an unknown one given an ArduPilot mission."""
    return vehicle_autopilot == "ardupilot" or (vehicle_autopilot == "generic" and mission.autopilot == "ardupilot")


def _command_label(command: int) -> str:
    try:
        return MavCmd(command).name
    except ValueError:
        return f"command {command}"


def with_items(mission: Mission, items: Sequence[MissionItem]) -> Mission:
    """A copy of ``mission`` with other mission items."""
    return replace(mission, items=tuple(items))
