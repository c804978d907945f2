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
import time
from collections.abc import Callable, Sequence
from typing import Any

from mavsurv.errors import InputError, LinkError, LinkTimeout, MissionRejected, VerifyError
from mavsurv.link.address import Address, parse_url
from mavsurv.link.commands import HOME_TIMEOUT_S, READY_TIMEOUT_S, START_RETRY_S, CommandLink
from mavsurv.link.discovery import wait_for_vehicle
from mavsurv.link.download import download_items
from mavsurv.link.pump import open_connection
from mavsurv.link.records import (
    AUTOPILOT_NAMES,
    GCS_COMPONENT_ID,
    GCS_SYSTEM_ID,
    LinkParams,
    ProgressFn,
    UploadResult,
    result_name,
    uses_home_slot,
)
from mavsurv.link.verify import mission_differences
from mavsurv.mission.items import MavMissionResult, Mission, MissionItem, MissionType
from mavsurv.wire import frames
from mavsurv.wire.signing import install

log = logging.getLogger(__name__)

_TYPE_LABEL = {0: "mission", 1: "fence", 2: "rally", 255: "all"}
_REQUESTS = frozenset({"MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"})


class VehicleLink(CommandLink):
    """A connected vehicle.  Use :meth:`connect`; close with :meth:`close` or ``with``.

    Besides the :class:`~mavsurv.link.pump.MessagePump` attributes (address,
    target_system/component, armed, statustexts, ...):

    Attributes:
        autopilot: "px4", "ardupilot" or "generic" (from HEARTBEAT.autopilot).
        params: protocol timeouts and retries.
    """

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
        target_sysid: int | None = None,
        target_compid: int | None = None,
        discover_s: float = 0.0,
        status: Callable[[str], None] | None = None,
        signing_key: bytes | None = None,
        refused_give_up_s: float | None = None,
        defer_discovery: bool = False,
    ) -> VehicleLink:
        """Open the link and wait for the vehicle's HEARTBEAT.

        Args:
            url: ``udpout:HOST:PORT``, ``udpin:HOST:PORT``, ``tcp:HOST:PORT`` or an :class:`Address`.
            timeout_s: how long to wait for a vehicle HEARTBEAT.
            params: protocol timeouts and retries.
            source_system: our sysid.
            source_component: our compid.
            target_sysid: talk to this vehicle only (None: the one heard).
            target_compid: and to this component of it (None: its autopilot).
            discover_s: without a target, listen this long after the first vehicle HEARTBEAT
                for others (a vehicle sends one a second); several heard is an error.
            status: told "waiting for a heartbeat from ADDRESS..." when none came in the first 0.5 s.
            signing_key: sign every frame with this 32-byte MAVLink 2 key and accept only
                frames signed with it (see :mod:`mavsurv.wire.signing`).
            refused_give_up_s: over IPv4 ``--udp``, stop waiting this long after our datagrams
                start coming back "port unreachable" (nothing listens there); None waits ``timeout_s``.
            defer_discovery: return at the first vehicle HEARTBEAT, the ``discover_s`` window kept open
                until :meth:`settle_discovery` (called before any command, parameter set or transfer).

        Raises:
            InputError: several vehicles answered and no target was given (the message lists them).
            AddressError: the URL is malformed.
            LinkError: the port cannot be opened or connected.
            LinkTimeout: no vehicle HEARTBEAT within ``timeout_s`` (message names the address and
                what to check).
        """
        addr = url if isinstance(url, Address) else parse_url(url)
        for label, ident in (("--target-sysid", target_sysid), ("--target-compid", target_compid)):
            if ident is not None and not 1 <= ident <= 255:
                raise InputError(f"{label} {ident} not understood (1..255)")
        conn = open_connection(addr, source_system, source_component)
        if signing_key is not None:
            install(conn.mav, signing_key)  # before the pump looks at it: no hand-framed (unsigned) frames
        link = cls(conn, str(addr), params or LinkParams())
        watching = refused_give_up_s is not None and link.watch_refusals(True)
        try:
            defer = defer_discovery and discover_s > 0 and target_sysid is None
            first = link._wait_vehicle(timeout_s, target_sysid, target_compid, 0.0 if defer else discover_s, status,
                                       hint=addr.silence_hint(),
                                       refused_give_up_s=refused_give_up_s if watching else None)
            if defer:
                link.open_discovery(first, discover_s)
        except BaseException:
            link.close()
            raise
        if watching:
            link.watch_refusals(False)
        return link

    def __enter__(self) -> VehicleLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _wait_vehicle(self, timeout_s: float, sysid: int | None = None, compid: int | None = None,
                      discover_s: float = 0.0, status: Callable[[str], None] | None = None, *, hint: str = "",
                      refused_give_up_s: float | None = None) -> Any:
        msg = wait_for_vehicle(self, timeout_s, sysid=sysid, compid=compid, discover_s=discover_s, status=status,
                               hint=hint, refused_give_up_s=refused_give_up_s)
        self.target_system = msg.get_srcSystem()
        self.target_component = msg.get_srcComponent()
        self.autopilot_id = msg.autopilot
        self.autopilot = AUTOPILOT_NAMES.get(msg.autopilot, "generic")
        self._note_heartbeat(msg)
        self._conn.target_system = self.target_system
        self._conn.target_component = self.target_component
        return msg

    def _encode_item(self, it: MissionItem) -> Any:
        return self._conn.mav.mission_item_int_encode(**self._ids(), **it.wire_fields())

    def _why(self) -> str:
        """What the link noticed that may explain a failure (other sysids, a reboot, a heartbeat gap)."""
        return self.health.explain((self.target_system, self.target_component))

    def _rejected(self, code: int, op: str, detail: str = "") -> MissionRejected:
        if code == MavMissionResult.MAV_MISSION_DENIED:
            busy = "the vehicle is busy with another transfer (another ground station?)"
            detail = f"{detail}; {busy}" if detail else busy
        return MissionRejected(result_name(code), op, detail=detail + self._why())

    def _upload_items(
        self, items: Sequence[MissionItem], mission_type: int, progress: Callable[[int], None]
    ) -> bool:
        """One upload transaction; returns whether the final ACK arrived (False: all items sent, ACK lost).

        Re-sends follow :class:`~mavsurv.link.retransmit.Retransmit` (adaptive timer, the devguide's give-up time).
        """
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

        rt = self._rtt
        send_count()
        requested: int | None = None  # the seq last asked for
        highest = -1  # the highest seq sent
        last_send = time.monotonic()
        first: float | None = last_send  # when the awaited answer's message was sent; None once re-sent (Karn)
        attempt = 0
        rt.progress(last_send)
        next_reply = self._next_request_fast if self._fast and self._slice_s else self._recv
        while True:
            wait = p.timeout_s if requested is None or requested == count - 1 else p.item_timeout_s
            msg = next_reply(last_send + rt.rto_s(wait, attempt), _REQUESTS)
            now = time.monotonic()
            if msg is None:
                if rt.given_up(now, wait):
                    if count and highest == count - 1:
                        return False
                    raise LinkTimeout(op, self.address, seq=requested,
                                      detail=("the vehicle stopped answering" if requested is not None
                                              else "no item request after MISSION_COUNT") + self._why())
                log.debug("%s: no answer after item %s; re-sending", op, requested)
                if requested is None:
                    send_count()
                else:
                    send_item(requested)
                last_send, first, attempt = now, None, attempt + 1
                rt.resends += 1
                continue
            if msg.mission_type != mission_type:
                continue
            if msg.get_type() == "MISSION_ACK":
                if msg.type == MavMissionResult.MAV_MISSION_ACCEPTED:
                    if count == 0 or highest == count - 1:
                        if first is not None:
                            rt.sample(now - first)
                        return True
                    continue  # a stale ACK of an earlier transaction
                if (msg.type == MavMissionResult.MAV_MISSION_NO_SPACE and requested is None
                        and now - began < p.ready_timeout_s):
                    # ArduPilot SITL is not ready for missions in its first seconds: wait, ask again.
                    self._recv(now + 0.5, frozenset())
                    self._drain()
                    send_count()
                    last_send, first, attempt = time.monotonic(), None, 0
                    rt.progress(last_send)
                    continue
                raise self._rejected(msg.type, op, f"at item {requested}" if requested is not None else "")
            seq = msg.seq
            if not 0 <= seq < count:
                continue  # a request left over from an earlier, longer upload
            if first is not None and seq == (0 if requested is None else requested + 1):
                rt.sample(now - first)
            send_item(seq)
            new = seq > highest
            requested = seq
            if new:
                highest = seq
                progress(seq + 1)
            last_send, first, attempt = now, (now if new else None), 0
            rt.progress(now)  # the vehicle is alive and asking: the give-up clock starts again

    def _download_items(self, mission_type: int, progress: Callable[[int, int], None] | None,
                        phase: str = "download") -> list[MissionItem]:
        """Download one plan type; ``phase`` names the step in messages ("download", "read-back")."""
        return download_items(self, mission_type, progress, phase)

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
        self.settle_discovery()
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
            raise LinkTimeout("mission upload", self.address,
                              detail="all items sent but no final MISSION_ACK, and not verified (--no-verify)"
                              + self._why())
        if verify:
            ardupilot = uses_home_slot(self.autopilot, mission)
            for mtype, its in parts:
                got = self._download_items(mtype, report_down, phase="read-back")
                diffs = mission_differences(its, got, home_slot=ardupilot and mtype == MissionType.MISSION,
                                            ardupilot=ardupilot)
                if diffs:
                    more = f" (+{len(diffs) - 1} more)" if len(diffs) > 1 else ""
                    raise VerifyError(f"{_TYPE_LABEL[mtype]} read back from {self.address} differs: "
                                      f"{diffs[0]}{more}{self._why()}")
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

    def clear(self, mission_type: int = MissionType.ALL) -> None:
        """Clear the vehicle's mission (MISSION_CLEAR_ALL; default: mission, fence and rally)."""
        self.settle_discovery()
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
                raise self._rejected(msg.type, op)
        raise LinkTimeout(op, self.address, detail="no MISSION_ACK" + self._why())

    def mission_count(self) -> int:
        """How many mission items the vehicle holds now (MISSION_REQUEST_LIST -> MISSION_COUNT, then ACK)."""
        p = self.params
        for _attempt in range(p.retries + 1):
            self._drain()
            self._conn.mav.mission_request_list_send(**self._ids(), mission_type=0)
            msg = self._recv(time.monotonic() + p.timeout_s, frozenset({"MISSION_COUNT"}))
            if msg is not None and msg.mission_type == 0:
                self._conn.mav.mission_ack_send(**self._ids(), type=MavMissionResult.MAV_MISSION_ACCEPTED,
                                                mission_type=0)
                return int(msg.count)
        raise LinkTimeout("start (mission check)", self.address, detail="no MISSION_COUNT" + self._why())

    def start(self, *, arm_timeout_s: float = READY_TIMEOUT_S, status: Callable[[str], None] | None = None,
              start_retry_s: float = START_RETRY_S, expect_items: int | None = None) -> None:
        """Arm and start the mission (see :meth:`CommandLink.start`), first checking the vehicle still holds it.

        Args:
            arm_timeout_s: keep retrying a refused arm this long.
            status: called with progress lines.
            start_retry_s: see :meth:`CommandLink.start`.
            expect_items: the number of mission items uploaded; the vehicle must report as many
                (a mission lost after the upload is refused here, before arming).

        Raises:
            LinkError: the vehicle holds another number of items (or none).
        """
        if expect_items is not None:
            held = self.mission_count()
            if held != expect_items:
                raise LinkError(f"start: the vehicle at {self.address} holds {held} mission items, not the "
                                f"{expect_items} uploaded; not arming (the mission was lost after the upload?)"
                                + self._why())
        super().start(arm_timeout_s=arm_timeout_s, status=status, start_retry_s=start_retry_s)
