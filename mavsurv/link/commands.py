"""Commands to a vehicle over the pump: COMMAND_LONG with retries, arming, starting the
mission the way each autopilot needs it, and the vehicle's home position.
"""

from __future__ import annotations

import math
import struct
import time
from collections.abc import Callable, Sequence
from typing import Any

from mavsurv.errors import CommandRejected, InputError, LinkError, LinkTimeout, VerifyError
from mavsurv.link.discovery import Discovery
from mavsurv.link.pump import MessagePump
from mavsurv.link.records import LinkParams, StatusFn, command_label, mav_result_name
from mavsurv.link.retransmit import Retransmit
from mavsurv.mission.items import MavCmd
from mavsurv.mission.storage import f32
from mavsurv.wire.dialect import mavlink

_COPTER_GUIDED = 4
_PX4_AUTO, _PX4_AUTO_MISSION = 4, 4
_MSG_HOME_POSITION = 242
_CMD_GET_HOME_POSITION = 410  # MAV_CMD_GET_HOME_POSITION, deprecated for REQUEST_MESSAGE(242) but still answered
_MSG_SYS_STATUS = 1
_PREARM_CHECK = 0x10000000  # MAV_SYS_STATUS_PREARM_CHECK (common.xml)
_RETRYABLE = frozenset({mavlink.MAV_RESULT_DENIED, mavlink.MAV_RESULT_TEMPORARILY_REJECTED,
                        mavlink.MAV_RESULT_FAILED})
READY_TIMEOUT_S = 120.0
"""Default wait for a vehicle to become ready to arm (PX4 ~35-38 s, ArduCopter ~40-45 s after boot, facts §1.6b)."""
ARM_RETRY_S = 2.0
"""Spacing of arm attempts where the vehicle does not report its pre-arm check."""
START_RETRY_S = 5.0
"""How long a refused mission start is retried (PX4 needs ~0.1 s after a fresh upload, facts §1.6b)."""
_PARAM_REAL32 = 9  # MAV_PARAM_TYPE_REAL32
#: MAV_PARAM_TYPE integer types -> struct format (UINT8, INT8, UINT16, INT16, UINT32, INT32).
_INT_FORMATS = {1: "<B", 2: "<b", 3: "<H", 4: "<h", 5: "<I", 6: "<i"}
HOME_TIMEOUT_S = 2.0
"""How long :meth:`CommandLink.home_position` waits for the vehicle's HOME_POSITION."""
PARAM_WAIT_S = 0.4
"""First wait for a batch of PARAM_VALUEs on a fast link (:meth:`CommandLink.read_params`; the re-send waits twice
as long): a vehicle answering 1 s late is still read, one without the parameter costs 1.2 s once."""


class CommandLink(MessagePump):
    """The command side of a connected vehicle (see :class:`~mavsurv.link.vehicle_link.VehicleLink`).

    Attributes:
        autopilot: "px4", "ardupilot" or "generic" (from HEARTBEAT.autopilot).
        params: protocol timeouts and retries.
    """

    def __init__(self, conn: Any, address: str, params: LinkParams) -> None:
        super().__init__(conn, address, params.heartbeat_period_s)
        self.params = params
        self.autopilot = "generic"
        self.autopilot_id = 0
        #: A discovery window still open (``VehicleLink.connect(defer_discovery=True)``), or None.
        self.discovery: Discovery | None = None

    def open_discovery(self, first: Any, discover_s: float) -> None:
        """Keep listening ``discover_s`` for other vehicles after ``first`` (their HEARTBEATs come via the pump)."""
        self.discovery = Discovery(first, time.monotonic() + discover_s)
        self.watch_heartbeats = self.discovery.note

    def settle_discovery(self) -> None:
        """Close an open discovery window before anything is changed (InputError: several vehicles heard)."""
        d = self.discovery
        if d is not None:
            try:
                d.settle(self)
            finally:
                self.discovery, self.watch_heartbeats = None, None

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

    # -- commands ---------------------------------------------------------------
    def command(self, command: int, params: Sequence[float] = (), *, timeout_s: float | None = None) -> int:
        """Send COMMAND_LONG (re-sent with rising confirmation) and return the MAV_RESULT code.

        Raises:
            LinkTimeout: no COMMAND_ACK after the retries.
        """
        self.settle_discovery()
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
        raise LinkTimeout(command_label(command), self.address, detail="no COMMAND_ACK")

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

    def _label(self) -> str:
        name = {"px4": "PX4", "ardupilot": "ArduPilot"}.get(self.autopilot, "the vehicle")
        return f"{name} at {self.address}"

    def prearm_healthy(self) -> bool | None:
        """SYS_STATUS's pre-arm check (MAV_SYS_STATUS_PREARM_CHECK): passed, not passed, or None if not reported."""
        st = self._latest.get("SYS_STATUS")
        if st is None or not st.onboard_control_sensors_present & _PREARM_CHECK:
            return None
        return bool(st.onboard_control_sensors_health & _PREARM_CHECK)

    def arm(self, *, timeout_s: float = READY_TIMEOUT_S, status: StatusFn | None = None) -> bool:
        """Arm once the vehicle is ready to, waiting up to ``timeout_s`` (a fresh autopilot needs ~40 s).

        A first attempt learns the vehicle's reason; then, where the vehicle reports its
        pre-arm check in SYS_STATUS (PX4, ArduPilot), we wait for it to pass before asking
        again; otherwise attempts are spaced :data:`ARM_RETRY_S` apart.  Meanwhile ``status``
        gets "waiting for VEHICLE to be ready to arm (REASON)…" with the vehicle's latest
        (joined) STATUSTEXT, when the reason changes and every 10 s.

        Returns:
            True if we armed it, False if it was armed already.

        Raises:
            CommandRejected: still refused at the deadline (with the vehicle's last reason).
        """
        if self.armed:
            return False
        deadline = time.monotonic() + timeout_s
        self.statustexts.clear()
        self._send_command(MavCmd.REQUEST_MESSAGE, [float(_MSG_SYS_STATUS)])  # a first SYS_STATUS now
        self._recv(time.monotonic() + 0.3, frozenset({"SYS_STATUS"}))
        shown: tuple[str, float] = ("", -math.inf)

        def waiting(reason: str) -> None:
            nonlocal shown
            now = time.monotonic()
            if status is not None and (reason != shown[0] or now - shown[1] >= 10.0):
                status(f"waiting for {self._label()} to be ready to arm ({reason})…")
                shown = (reason, now)

        while True:
            tried = time.monotonic()
            seen = self.statustexts_seen
            res = self.command(MavCmd.COMPONENT_ARM_DISARM, [1.0])
            if res == mavlink.MAV_RESULT_ACCEPTED:
                return True
            retry = res in _RETRYABLE and tried + ARM_RETRY_S <= deadline
            # The vehicle's STATUSTEXT with the reason usually follows its COMMAND_ACK (PX4's in two chunks).
            until = time.monotonic() + 1.0
            while self.statustexts_seen == seen and time.monotonic() < until:
                self._recv(until, frozenset({"STATUSTEXT"}))
            self._recv(time.monotonic() + 0.05, frozenset())  # a further chunk of the same text
            reason = self._last_status()
            if not retry:
                raise CommandRejected("arm", mav_result_name(res),
                                      f"{reason} (not ready after {timeout_s:g} s)" if reason
                                      else f"gave up after {timeout_s:g} s")
            waiting(reason or mav_result_name(res))
            if self.prearm_healthy() is False:
                # Ask again only once the vehicle reports its pre-arm check passed (or at the deadline).
                while self.prearm_healthy() is False and time.monotonic() < deadline:
                    self._recv(min(deadline, time.monotonic() + 0.5), frozenset())
                    waiting(self._last_status() or reason or "pre-arm checks not passed")
            else:
                self._recv(tried + ARM_RETRY_S, frozenset())  # spaced out: a booting vehicle needs tens of seconds

    def disarm(self) -> bool:
        """Disarm (no force); True if the vehicle accepted."""
        return bool(self.command(MavCmd.COMPONENT_ARM_DISARM, [0.0]) == mavlink.MAV_RESULT_ACCEPTED)

    def start(self, *, arm_timeout_s: float = READY_TIMEOUT_S, status: StatusFn | None = None,
              start_retry_s: float = START_RETRY_S) -> None:
        """Arm and start the uploaded mission the way the autopilot needs it.

        ArduCopter: GUIDED, arm, MISSION_START (which switches to AUTO).
        PX4: arm, MISSION_START; if that is refused, DO_SET_MODE AUTO/MISSION (4/4).
        A refused start is retried for ``start_retry_s`` (PX4 marks a fresh upload valid
        only ~0.1 s after its final ACK, facts §1.6b); if it finally fails, the vehicle
        we armed is disarmed again before the error is raised.

        Raises:
            CommandRejected: arming or starting refused (the message says if we disarmed).
        """
        flag = float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
        if self.autopilot == "ardupilot":
            self._command_ok(MavCmd.DO_SET_MODE, [flag, float(_COPTER_GUIDED)], "set mode GUIDED")
        armed_here = self.arm(timeout_s=arm_timeout_s, status=status)
        deadline = time.monotonic() + start_retry_s
        said = False
        while True:
            label, res = "MISSION_START", self.command(MavCmd.MISSION_START, [0.0, 0.0])
            if res == mavlink.MAV_RESULT_ACCEPTED:
                return
            if self.autopilot == "px4":
                label, res = "set mode AUTO.MISSION", self.command(
                    MavCmd.DO_SET_MODE, [flag, float(_PX4_AUTO), float(_PX4_AUTO_MISSION)])
                if res == mavlink.MAV_RESULT_ACCEPTED:
                    return
            if res not in _RETRYABLE or time.monotonic() + 0.2 > deadline:
                break
            if status is not None and not said:
                status(f"mission start refused ({mav_result_name(res)}); retrying for {start_retry_s:g} s")
                said = True
            self._recv(time.monotonic() + 0.2, frozenset())
        self._recv(time.monotonic() + 0.2, frozenset())
        reason = self._last_status()
        if armed_here:
            try:
                done = self.disarm()
            except LinkError:
                done = False
            reason = f"{reason}; " if reason else ""
            reason += "the vehicle was disarmed again" if done else "disarming it FAILED: it is still armed"
        raise CommandRejected(label, mav_result_name(res), reason)

    # -- parameters ---------------------------------------------------------------
    def get_param(self, name: str) -> tuple[float, int] | None:
        """``(value, MAV_PARAM_TYPE)`` of a parameter (PARAM_REQUEST_READ, retried), or None if it is unknown."""
        msg = self._param_exchange(name, lambda: self._conn.mav.param_request_read_send(
            self.target_system, self.target_component, name.encode(), -1))
        if msg is None:
            return None
        return self._param_decode(msg.param_value, msg.param_type), int(msg.param_type)

    _rt: Retransmit | None = None

    @property
    def _rtt(self) -> Retransmit:
        """The link's round-trip estimate and re-send clock (kept across transfers and requests)."""
        if self._rt is None:
            self._rt = Retransmit(self.params.retries)
        return self._rt

    def param_wait_s(self) -> float:
        """First wait of :meth:`read_params`: :data:`PARAM_WAIT_S`, or 4 re-send timers of a slower link."""
        rt = self._rtt
        if rt.srtt_s is None:
            return PARAM_WAIT_S
        return min(max(PARAM_WAIT_S, 4 * (rt.srtt_s + 4 * rt.rttvar_s)), self.params.timeout_s)

    def read_params(self, groups: Sequence[Sequence[str]], *,
                    wait_s: float | None = None) -> dict[str, tuple[float, int]]:
        """Read parameters together: every PARAM_REQUEST_READ at once, those still unanswered re-sent once.

        Each group holds the names one quantity may have (renamed across firmware versions);
        a group is done once any of its names answered.  The first wait is ``wait_s``
        (default :meth:`param_wait_s`), the re-send waits twice as long, and answers still
        coming in extend the wait.  PX4 and ArduPilot do not answer a name they lack, so a
        name that stays unanswered is not on this vehicle: it is left out of the result.

        Returns:
            name -> (value, MAV_PARAM_TYPE) of the parameters that answered.
        """
        wanted = [tuple(g) for g in groups if g]
        names = {n for g in wanted for n in g}
        got: dict[str, Any] = {}
        base = self.param_wait_s() if wait_s is None else wait_s
        self._drain()  # a late answer to an earlier read is not this read's answer

        def open_names() -> list[str]:
            return list(dict.fromkeys(n for g in wanted if not any(m in got for m in g) for n in g))

        for attempt in range(2):
            todo = open_names()
            if not todo:
                break
            for name in todo:
                self._conn.mav.param_request_read_send(self.target_system, self.target_component, name.encode(), -1)
            deadline = time.monotonic() + base * (attempt + 1)
            while open_names() and (msg := self._recv(deadline, frozenset({"PARAM_VALUE"}))) is not None:
                pid = str(msg.param_id).split("\x00", 1)[0]
                if pid in names and pid not in got:
                    got[pid] = msg
                    deadline = max(deadline, time.monotonic() + base)  # the vehicle is working through them
        return {n: (self._param_decode(m.param_value, m.param_type), int(m.param_type)) for n, m in got.items()}

    def require_param(self, name: str) -> tuple[float, int]:
        """:meth:`get_param` of a parameter that must exist.

        Raises:
            InputError: a malformed name.
            LinkTimeout: no PARAM_VALUE (the vehicle has no such parameter).
        """
        if not 1 <= len(name) <= 16 or not name.isascii():
            raise InputError(f"parameter name {name!r} not understood (1-16 ASCII characters)")
        got = self.get_param(name)
        if got is None:
            raise LinkTimeout(f"parameter {name}", self.address,
                              detail=f"no PARAM_VALUE: the vehicle has no parameter {name}")
        return got

    def set_param(self, name: str, value: float) -> float:
        """Set a parameter (PARAM_SET) and check the PARAM_VALUE the vehicle answers with.

        The type is learnt first (PARAM_REQUEST_READ); integer types go out as PX4
        expects them (bytewise) or as ArduPilot does (a plain cast).

        Returns:
            The value the vehicle reports back.

        Raises:
            InputError: a malformed name, or a fraction for an integer parameter.
            LinkTimeout: no PARAM_VALUE (the vehicle has no such parameter).
            VerifyError: the vehicle reports another value than the one set.
        """
        self.settle_discovery()
        ptype = self.require_param(name)[1]
        if ptype != _PARAM_REAL32 and value != int(value):
            raise InputError(f"--set-param {name}={value:g}: {name} is an integer parameter")
        wire = self._param_encode(value, ptype)
        msg = self._param_exchange(name, lambda: self._conn.mav.param_set_send(
            self.target_system, self.target_component, name.encode(), wire, ptype))
        if msg is None:
            raise LinkTimeout(f"parameter {name}", self.address, detail="no PARAM_VALUE after PARAM_SET")
        got = self._param_decode(msg.param_value, msg.param_type)
        if f32(got) != f32(value):
            raise VerifyError(f"parameter {name} read back from {self.address} as {got:g}, not {value:g}")
        return got

    def _param_exchange(self, name: str, send: Callable[[], None]) -> Any:
        """Send (re-sent up to ``retries`` times) until a PARAM_VALUE for ``name`` arrives; None if none does."""
        for _attempt in range(self.params.retries + 1):
            send()
            deadline = time.monotonic() + self.params.timeout_s
            while (msg := self._recv(deadline, frozenset({"PARAM_VALUE"}))) is not None:
                if str(msg.param_id).split("\x00", 1)[0] == name:
                    return msg
        return None

    def _bytewise(self) -> bool:
        return self.autopilot == "px4"  # PX4 packs integer params into the float's bytes; ArduPilot casts

    def _param_encode(self, value: float, ptype: int) -> float:
        if ptype == _PARAM_REAL32 or not self._bytewise():
            return float(value)
        fmt = _INT_FORMATS.get(ptype, "<i")
        raw = struct.pack(fmt, int(value)).ljust(4, b"\x00")
        return float(struct.unpack("<f", raw)[0])

    def _param_decode(self, wire: float, ptype: int) -> float:
        if ptype == _PARAM_REAL32 or not self._bytewise():
            return float(wire)
        fmt = _INT_FORMATS.get(ptype, "<i")
        raw = struct.pack("<f", wire)[: struct.calcsize(fmt)]
        return float(struct.unpack(fmt, raw)[0])

    def set_message_interval(self, message_id: int, interval_s: float) -> int:
        """Ask for a message stream (MAV_CMD_SET_MESSAGE_INTERVAL); returns the MAV_RESULT code."""
        return self.command(MavCmd.SET_MESSAGE_INTERVAL, [float(message_id), interval_s * 1e6])
