"""The same upload / verify / start as :mod:`mavsurv.link.vehicle_link`, through MAVSDK-Python 4.x ``MissionRaw``.

MAVSDK-Python 4 calls the MAVSDK C++ library in-process (ctypes, no
``mavsdk_server``).  It is imported lazily: without it,
:class:`~mavsurv.errors.DependencyNotInstalled` is raised.  Results and errors
are mapped to mavsurv's own (:class:`~mavsurv.link.records.UploadResult`,
:class:`~mavsurv.errors.MissionRejected` naming the MAV_MISSION_RESULT, ...), so
the CLI reports both backends the same way.

The vehicle's STATUSTEXT lines come through ``Telemetry.subscribe_status_text``
(a MAVSDK thread appends them to :attr:`MavsdkLink.statustexts`), so a refused
arm is reported with the vehicle's reason, as the pymavlink backend does.

Known difference: MAVSDK has no GUIDED-mode call, so for ArduCopter the start
is arm + ``MissionRaw.start_mission`` (MAVSDK switches to AUTO) instead of
GUIDED + arm + MISSION_START; on a real ArduCopter prefer the pymavlink backend.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

from mavsurv.errors import (
    CommandRejected,
    DependencyNotInstalled,
    LinkError,
    LinkTimeout,
    MissionRejected,
    VerifyError,
)
from mavsurv.link.address import Address, parse_url
from mavsurv.link.commands import ARM_RETRY_S, READY_TIMEOUT_S, START_RETRY_S
from mavsurv.link.records import (
    GCS_COMPONENT_ID,
    GCS_SYSTEM_ID,
    LinkParams,
    UploadResult,
    uses_home_slot,
)
from mavsurv.link.verify import mission_differences
from mavsurv.mission.items import Mission, MissionItem, MissionType
from mavsurv.mission.storage import f32

_TYPE_LABEL = {0: "mission", 1: "fence", 2: "rally"}
# MissionRawResult name -> the MAV_MISSION_RESULT it stands for.
_RESULT_AS_MAV = {
    "TOO_MANY_MISSION_ITEMS": "MAV_MISSION_NO_SPACE",
    "DENIED": "MAV_MISSION_DENIED",
    "UNSUPPORTED": "MAV_MISSION_UNSUPPORTED",
    "INVALID_SEQUENCE": "MAV_MISSION_INVALID_SEQUENCE",
    "TRANSFER_CANCELLED": "MAV_MISSION_OPERATION_CANCELLED",
    "INVALID_ARGUMENT": "MAV_MISSION_INVALID",
    "ERROR": "MAV_MISSION_ERROR",
}
# Results worth retrying while the vehicle is still starting up.
_RETRY_AT_START = frozenset({"TOO_MANY_MISSION_ITEMS", "BUSY"})


def _import_mavsdk() -> Any:
    try:
        import mavsdk
        from mavsdk.plugins.action import Action
        from mavsdk.plugins.mission_raw import MissionRaw
        from mavsdk.plugins.telemetry import Telemetry
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise DependencyNotInstalled(
            f"--backend mavsdk needs MAVSDK-Python 4.x (pip install 'mavsdk>=4.1,<5'): {exc}"
        ) from None
    return mavsdk, MissionRaw, Action, Telemetry


def mavsdk_url(address: Address) -> str:
    """Our address -> a MAVSDK connection URL (``udpout://H:P``, ``udpin://H:P``, ``tcpout://H:P``)."""
    scheme = {"udp": "udpout", "udpin": "udpin", "tcp": "tcpout"}[address.kind]
    return f"{scheme}://{address.host}:{address.port}"


def _to_raw(mod: Any, it: MissionItem) -> Any:
    return mod.MissionItem(**it.wire_fields())


def _raw_items(mod: Any, items: Sequence[MissionItem]) -> list[Any]:
    """MAVSDK wants exactly one item marked current (CURRENT_INVALID otherwise): the first, unless one is."""
    raw = [_to_raw(mod, it) for it in items]
    if raw and not any(r.current == 1 for r in raw):
        raw[0].current = 1
    return raw


def _quiet_mavsdk_log(mavsdk: Any) -> None:
    """Send MAVSDK's own log lines to Python logging (debug) instead of stdout."""
    import logging

    sdk_log = logging.getLogger(__name__ + ".sdk")

    def handler(level: Any, message: str, file: str | None, line: int) -> bool:
        sdk_log.debug("%s: %s", getattr(level, "name", level), message)
        return True

    mavsdk.log_subscribe(handler)


def _from_raw(r: Any) -> MissionItem:
    try:
        return MissionItem.from_wire(
            r, current=min(int(r.current), 1), autocontinue=min(int(r.autocontinue), 1), x=int(r.x), y=int(r.y)
        )
    except ValueError as exc:
        raise LinkError(f"vehicle sent an unusable item {r.seq}: {exc}") from None


class MavsdkLink:
    """A vehicle connected through MAVSDK.  Use :meth:`connect`; close with :meth:`close` or ``with``.

    Attributes:
        address: the peer, for messages.
        autopilot: "px4", "ardupilot" or "generic".
        statustexts: the vehicle's latest STATUSTEXT lines (filled from a MAVSDK thread).
    """

    def __init__(self, sdk: Any, system: Any, address: str, params: LinkParams) -> None:
        self._sdk = sdk
        self._system = system
        self.address = address
        self.params = params
        mavsdk, mission_raw_cls, action_cls, telemetry_cls = _import_mavsdk()
        self._raw_mod = __import__("mavsdk.plugins.mission_raw.mission_raw", fromlist=["MissionItem"])
        self._mission = mission_raw_cls(system)
        self._action = action_cls(system)
        self.statustexts: deque[str] = deque(maxlen=20)
        self._statustexts_seen = 0  # a counter: the deque's length stops growing at maxlen
        self._telemetry = telemetry_cls(system)
        from mavsdk.plugins.param import Param

        self._param = Param(system)
        self._telemetry.subscribe_status_text(self._on_status_text)
        kind = system.autopilot_type()
        self.autopilot = {mavsdk.Autopilot.PX4: "px4", mavsdk.Autopilot.ARDUPILOT: "ardupilot"}.get(kind, "generic")

    @classmethod
    def connect(cls, url: str | Address, *, timeout_s: float = 10.0, params: LinkParams | None = None) -> MavsdkLink:
        """Connect and wait for an autopilot.

        Raises:
            DependencyNotInstalled: mavsdk is not importable.
            LinkError: the connection cannot be opened.
            LinkTimeout: no autopilot heartbeat within ``timeout_s``.
        """
        addr = url if isinstance(url, Address) else parse_url(url)
        mavsdk = _import_mavsdk()[0]
        _quiet_mavsdk_log(mavsdk)
        cfg = mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
        cfg.system_id = GCS_SYSTEM_ID
        cfg.component_id = GCS_COMPONENT_ID
        sdk = mavsdk.Mavsdk(cfg)
        try:
            res = sdk.add_any_connection(mavsdk_url(addr))
            if res != mavsdk.ConnectionResult.SUCCESS:
                raise LinkError(f"cannot open {addr}: MAVSDK {getattr(res, 'name', res)}")
            system = sdk.first_autopilot(timeout_s)
            if system is None:
                raise LinkTimeout("heartbeat", str(addr),
                                  detail=f"no vehicle HEARTBEAT in {timeout_s:g} s; {addr.silence_hint()}")
            return cls(sdk, system, str(addr), params or LinkParams())
        except BaseException:
            sdk.destroy()
            raise

    def close(self) -> None:
        """Release MAVSDK."""
        for plugin in (self._telemetry, self._mission, self._action, self._param):
            plugin.destroy()
        self._sdk.destroy()

    def __enter__(self) -> MavsdkLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _on_status_text(self, status_text: Any, _user_data: Any) -> None:
        # Called on a MAVSDK thread; deque.append is atomic.  Must not raise (MAVSDK would print it).
        self.statustexts.append(str(getattr(status_text, "text", "")).split("\x00", 1)[0].rstrip())
        self._statustexts_seen += 1

    def _reason_after(self, seen: int, wait_s: float) -> str:
        """The vehicle's latest STATUSTEXT, waiting up to ``wait_s`` for one newer than the ``seen``-th."""
        deadline = time.monotonic() + wait_s
        # The STATUSTEXT with the reason usually follows the COMMAND_ACK MAVSDK has just returned on.
        while self._statustexts_seen == seen and time.monotonic() < deadline:
            time.sleep(0.02)
        return self.statustexts[-1] if self.statustexts else ""

    def _mission_error(self, exc: Any, op: str) -> Exception:
        name = exc.result.name
        if name == "TIMEOUT":
            return LinkTimeout(op, self.address, detail="MAVSDK timed out")
        if name == "NO_SYSTEM":
            return LinkTimeout(op, self.address, detail="the vehicle is gone")
        return MissionRejected(_RESULT_AS_MAV.get(name, f"MAVSDK {name}"), op)

    def _call(self, fn: Callable[..., Any], op: str, *args: Any) -> Any:
        from mavsdk.plugins.mission_raw.mission_raw import MissionRawError

        began = time.monotonic()
        while True:
            try:
                return fn(*args)
            except MissionRawError as exc:
                if exc.result.name in _RETRY_AT_START and time.monotonic() - began < self.params.ready_timeout_s \
                        and op.endswith("upload"):
                    time.sleep(0.5)  # ArduPilot SITL answers NO_SPACE during its first seconds
                    continue
                raise self._mission_error(exc, op) from None

    def upload(
        self, mission: Mission, *, fence: bool = False, verify: bool = True,
        progress: Callable[[int, int], None] | None = None,
    ) -> UploadResult:
        """Upload (and verify) like :meth:`mavsurv.link.vehicle_link.VehicleLink.upload`."""
        t0 = time.monotonic()
        parts: list[tuple[int, Sequence[MissionItem]]] = [(MissionType.MISSION, mission.items)]
        if fence:
            extra = ((MissionType.FENCE, mission.fence), (MissionType.RALLY, mission.rally))
            parts += [(t, its) for t, its in extra if its]
        uploaders = {0: self._mission.upload_mission, 1: self._mission.upload_geofence,
                     2: self._mission.upload_rally_points}
        downloaders = {0: self._mission.download_mission, 1: self._mission.download_geofence,
                       2: self._mission.download_rallypoints}
        total = sum(len(its) for _, its in parts) * (2 if verify else 1)
        done = 0
        for mtype, its in parts:
            self._call(uploaders[mtype], f"{_TYPE_LABEL[mtype]} upload", _raw_items(self._raw_mod, its))
            done += len(its)
            if progress is not None:
                progress(done, total)
        if verify:
            ardupilot = uses_home_slot(self.autopilot, mission)
            for mtype, its in parts:
                got = [_from_raw(r) for r in self._call(downloaders[mtype], f"{_TYPE_LABEL[mtype]} read-back")]
                diffs = mission_differences(its, got, home_slot=ardupilot and mtype == MissionType.MISSION,
                                            ardupilot=ardupilot)
                if diffs:
                    raise VerifyError(f"{_TYPE_LABEL[mtype]} read back from {self.address} differs: "
                                      f"{diffs[0]}")
                done += len(its)
                if progress is not None:
                    progress(done, total)
        return UploadResult(counts={_TYPE_LABEL[t]: len(its) for t, its in parts}, verified=verify,
                            acknowledged=True, elapsed_s=time.monotonic() - t0)

    def download_items(self, mission_type: int = MissionType.MISSION) -> tuple[MissionItem, ...]:
        """Download one mission type's items."""
        fn = {0: self._mission.download_mission, 1: self._mission.download_geofence,
              2: self._mission.download_rallypoints}[int(mission_type)]
        return tuple(_from_raw(r) for r in self._call(fn, f"{_TYPE_LABEL[int(mission_type)]} download"))

    def clear(self) -> None:
        """Clear the mission."""
        self._call(self._mission.clear_mission, "mission clear")

    def _label(self) -> str:
        name = {"px4": "PX4", "ardupilot": "ArduPilot"}.get(self.autopilot, "the vehicle")
        return f"{name} at {self.address}"

    def set_param(self, name: str, value: float) -> float:
        """Set a parameter through MAVSDK's Param plugin and read it back (float, or int if it is one).

        Raises:
            LinkTimeout: the vehicle has no such parameter (or does not answer).
            VerifyError: it reports another value than the one set.
        """
        from mavsdk.plugins.param.param import ParamError

        param = self._param
        try:
            try:
                param.set_param_float(name, float(value))
                got = float(param.get_param_float(name))
            except ParamError as exc:
                if exc.result.name not in ("WRONG_TYPE", "TYPE_MISMATCH") or value != int(value):
                    raise
                param.set_param_int(name, int(value))
                got = float(param.get_param_int(name))
        except ParamError as exc:
            raise LinkTimeout(f"parameter {name}", self.address,
                              detail=f"MAVSDK {exc.result.name} (has the vehicle a parameter {name}?)") from None
        if f32(got) != f32(value):
            raise VerifyError(f"parameter {name} read back from {self.address} as {got:g}, not {value:g}")
        return got

    def start(self, *, arm_timeout_s: float = READY_TIMEOUT_S, status: Callable[[str], None] | None = None,
              start_retry_s: float = START_RETRY_S) -> None:
        """Arm once the vehicle is ready (up to ``arm_timeout_s``) and start the mission, as MAVSDK allows.

        MAVSDK reports the pre-arm check only as ``Telemetry.health().is_armable``, so arm
        attempts are spaced :data:`~mavsurv.link.commands.ARM_RETRY_S` apart with
        "waiting for VEHICLE to be ready to arm (REASON)…" through ``status`` (MAVSDK joins
        chunked STATUSTEXT itself).  A refused start is retried for ``start_retry_s``;
        if it finally fails, the vehicle armed here is disarmed again.

        Raises:
            CommandRejected: arming or starting refused (with the vehicle's last reason).
        """
        from mavsdk.plugins.action.action import ActionError
        from mavsdk.plugins.mission_raw.mission_raw import MissionRawError

        deadline = time.monotonic() + arm_timeout_s
        self.statustexts.clear()
        shown = ("", -1e9)
        armed_here = not self._telemetry.armed()
        while armed_here:
            seen = self._statustexts_seen
            tried = time.monotonic()
            try:
                self._action.arm()
                break
            except ActionError as exc:
                name = exc.result.name
                retry = name in ("COMMAND_DENIED", "BUSY", "FAILED") and tried + ARM_RETRY_S <= deadline
                reason = self._reason_after(seen, 1.0 if retry else 0.3)
                if not retry:
                    raise CommandRejected("arm", f"MAVSDK {name}",
                                          f"{reason} (not ready after {arm_timeout_s:g} s)" if reason
                                          else f"gave up after {arm_timeout_s:g} s") from None
                reason = reason or ("pre-arm checks not passed" if not self._telemetry.health().is_armable
                                    else f"MAVSDK {name}")
                now = time.monotonic()
                if status is not None and (reason != shown[0] or now - shown[1] >= 10.0):
                    status(f"waiting for {self._label()} to be ready to arm ({reason})…")
                    shown = (reason, now)
                time.sleep(max(0.0, tried + ARM_RETRY_S - time.monotonic()))
        retry_until = time.monotonic() + start_retry_s
        while True:
            try:
                self._mission.start_mission()
                return
            except MissionRawError as exc:
                result = exc.result.name
                if result not in ("DENIED", "BUSY", "ERROR", "NO_MISSION_AVAILABLE") \
                        or time.monotonic() + 0.2 > retry_until:
                    break
                time.sleep(0.2)
        reason = self._reason_after(self._statustexts_seen, 0.2)
        if armed_here:
            try:
                self._action.disarm()
                done = True
            except ActionError:
                done = False
            reason = f"{reason}; " if reason else ""
            reason += "the vehicle was disarmed again" if done else "disarming it FAILED: it is still armed"
        raise CommandRejected("start mission", f"MAVSDK {result}", reason)
