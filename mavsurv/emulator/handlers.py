"""Incoming MAVLink: per-peer robust parsing and dispatch to the mission server, commands and params.

Every peer address gets its own pymavlink parser (``robust_parsing``: a bad
CRC or garbage yields BAD_DATA, which is skipped), so one peer's noise never
corrupts another's stream.  Messages addressed to another system id are
ignored; each reply goes back to the peer that asked.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any, Protocol

from mavsurv.emulator import protocol as proto
from mavsurv.emulator.commands import CMD_DO_SET_MISSION_CURRENT, CommandHandler
from mavsurv.emulator.navigator import Navigator
from mavsurv.emulator.params import Params
from mavsurv.emulator.readiness import Readiness, statustext_messages
from mavsurv.emulator.sockets import pack_next
from mavsurv.emulator.telemetry import Telemetry
from mavsurv.mission.items import GLOBAL_FRAMES, deg_to_e7
from mavsurv.wire.dialect import mavlink

SYSID = 1
COMPID = 1
_FTP_ACK, _FTP_NAK, _FTP_TERMINATE, _FTP_RESET, _FTP_ERR_FILE_NOT_FOUND = 128, 129, 1, 2, 10
_MSG_ID_SET_MODE, _PARAM_REAL32 = 11, 9
#: Peers not heard from for this long (real seconds) get no more telemetry.
PEER_TIMEOUT_S = 60.0
Addr = tuple[str, int]


@dataclass(slots=True)
class Peer:
    """One remote address: its parser and who spoke last from it."""

    parser: Any
    last_heard_s: float = 0.0
    sysid: int = 255
    compid: int = 0
    heard: int = field(default=0)


def _new_parser() -> Any:
    p = mavlink.MAVLink(None, srcSystem=SYSID, srcComponent=COMPID)
    p.robust_parsing = True
    return p


class VehicleHost(Protocol):
    """The parts of the emulator (:class:`~mavsurv.emulator.vehicle.Emulator`) the dispatcher drives."""

    commands: CommandHandler
    errors: int
    parse_errors: int
    signature_rejects: int
    sysid: int
    nav: Navigator
    params: Params
    server: proto.MissionServer
    telemetry: Telemetry

    readiness: Readiness

    def drain_events(self) -> None: ...
    def log_event(self, event: str, **data: Any) -> None: ...
    def send(self, msg: Any, addr: tuple[str, int] | None = None) -> None: ...


class Dispatcher:
    """Parses datagrams and routes messages for one vehicle (a :class:`VehicleHost`)."""

    def __init__(self, emu: VehicleHost) -> None:
        self.emu = emu
        self.peers: dict[Addr, Peer] = {}
        self.sysid = emu.sysid
        self._packer = mavlink.MAVLink(None, srcSystem=self.sysid, srcComponent=COMPID)
        self._handlers = {
            "MISSION_COUNT": self._mission_count,
            "MISSION_ITEM_INT": self._mission_item,
            "MISSION_ITEM": self._mission_item,
            "MISSION_REQUEST_LIST": self._mission_request_list,
            "MISSION_REQUEST_INT": self._mission_request,
            "MISSION_REQUEST": self._mission_request,
            "MISSION_CLEAR_ALL": self._mission_clear_all,
            "MISSION_ACK": self._mission_ack,
            "MISSION_SET_CURRENT": self._mission_set_current,
            "COMMAND_LONG": self._command,
            "COMMAND_INT": self._command,
            "SET_MODE": self._set_mode,
            "PARAM_REQUEST_LIST": self._param_request_list,
            "PARAM_REQUEST_READ": self._param_request_read,
            "PARAM_SET": self._param_set,
            "FILE_TRANSFER_PROTOCOL": self._ftp,
            "TIMESYNC": self._timesync,
            "PING": self._ping,
            "MISSION_WRITE_PARTIAL_LIST": self._partial,
            "MISSION_REQUEST_PARTIAL_LIST": self._partial,
        }
        self._next_prune_s = 0.0
        self.keep: set[Addr] = set()

    # ---------------------------------------------------------------- wire
    def add_peer(self, addr: Addr) -> Peer:
        """Register a peer (heard from, or the ``--udp`` target)."""
        peer = self.peers.get(addr)
        if peer is None:
            peer = Peer(_new_parser(), time.monotonic())
            self.peers[addr] = peer
            self.emu.telemetry.next_heartbeat_s = 0.0  # greet a new peer at once: clients wait for it
            self.emu.log_event("peer", address=f"{addr[0]}:{addr[1]}")
        return peer

    def prune(self, now_s: float) -> None:
        """Forget peers silent for PEER_TIMEOUT_S (a restarted GCS comes back on a new port)."""
        if now_s < self._next_prune_s:
            return
        self._next_prune_s = now_s + 1.0
        for addr in [a for a, p in self.peers.items() if now_s - p.last_heard_s > PEER_TIMEOUT_S]:
            if addr not in self.keep:
                del self.peers[addr]
                self.emu.log_event("peer_gone", address=f"{addr[0]}:{addr[1]}")

    def pack(self, msg: Any) -> bytes:
        """Serialise with our sysid/compid and sequence counter (+1 per message: :func:`pack_next`)."""
        return pack_next(msg, self._packer)

    def datagram(self, data: bytes, addr: Addr, now_s: float) -> None:
        """Parse one datagram and dispatch its messages; nothing in it can raise out of here."""
        peer = self.add_peer(addr)
        self.emu.readiness.heard(addr)
        try:
            msgs = peer.parser.parse_buffer(data) or []
        except Exception as exc:  # pymavlink raises assorted errors on hostile input: count, log, go on
            peer.parser = _new_parser()
            self._parse_error(addr, type(exc).__name__)
            return
        for msg in msgs:
            mtype = msg.get_type()
            if mtype == "BAD_DATA":
                self._parse_error(addr, str(getattr(msg, "reason", "")))
                continue
            peer.last_heard_s = now_s
            peer.sysid, peer.compid = msg.get_srcSystem(), msg.get_srcComponent()
            peer.heard += 1
            target = getattr(msg, "target_system", 0)
            if target not in (0, self.sysid):
                continue  # for another vehicle
            handler = self._handlers.get(mtype)
            if handler is None:
                continue
            try:
                handler(msg, addr, now_s)
            except (ValueError, TypeError, OverflowError, KeyError, IndexError) as exc:
                # A well-formed frame with absurd content; note it and go on.
                self.emu.errors += 1
                self.emu.log_event("bad_message", type=mtype, detail=str(exc))

    def _parse_error(self, addr: Addr, reason: str) -> None:
        """Count a frame that did not parse (bad CRC, garbage, bad signature) and log it."""
        emu = self.emu
        emu.parse_errors += 1
        if "signature" in reason:
            emu.signature_rejects += 1
        emu.log_event("parse_error", address=f"{addr[0]}:{addr[1]}", reason=reason[:80])

    def send_to(self, msg: Any, addr: Addr) -> None:
        """Send to one peer."""
        self.emu.send(msg, addr)

    def statustext(self, text: str, severity: int = 6) -> None:
        """STATUSTEXT to every peer, in 50-character chunks sharing one id when longer."""
        for m in statustext_messages(text, severity, self.emu.readiness.next_text_id()):
            self.emu.send(m)

    def replies(self, replies: Iterable[proto.Reply]) -> None:
        """Turn mission-server replies into messages."""
        emu = self.emu
        for r in replies:
            if isinstance(r, proto.Note):
                self.statustext(r.text, r.severity)
                emu.log_event(r.event, text=r.text)
                continue
            if isinstance(r, proto.Changed):
                if r.mission_type == 0:
                    emu.nav.set_mission(emu.server.plan(0))
                elif r.mission_type == 1:
                    emu.nav.geofence.set_items(emu.server.plan(1), emu.nav.geo)
                emu.log_event("plan_changed", mission_type=r.mission_type, count=len(emu.server.plan(r.mission_type)))
                continue
            key: tuple[Addr, int, int] = r.peer  # type: ignore[assignment]  # as built by _key()
            addr, sysid, compid = key
            if isinstance(r, proto.Request):
                cls = (
                    mavlink.MAVLink_mission_request_message if r.legacy else mavlink.MAVLink_mission_request_int_message
                )
                msg = cls(target_system=sysid, target_component=compid, seq=r.seq, mission_type=r.mission_type)
            elif isinstance(r, proto.Ack):
                msg = mavlink.MAVLink_mission_ack_message(
                    target_system=sysid, target_component=compid, type=int(r.result), mission_type=r.mission_type
                )
                if r.result != 0:
                    emu.log_event("mission_nack", result=r.result.name, mission_type=r.mission_type)
            elif isinstance(r, proto.Count):
                msg = mavlink.MAVLink_mission_count_message(
                    target_system=sysid, target_component=compid, count=r.count, mission_type=r.mission_type
                )
            else:
                it = r.item
                fields = it.wire_fields()
                fields["current"] = 1 if (it.mission_type == 0 and it.seq == emu.nav.current_seq) else 0
                msg = mavlink.MAVLink_mission_item_int_message(
                    target_system=sysid, target_component=compid, **fields
                )
            self.send_to(msg, addr)

    # ------------------------------------------------------------ mission
    def _key(self, msg: Any, addr: Addr) -> tuple[Addr, int, int]:
        return (addr, msg.get_srcSystem(), msg.get_srcComponent())

    def _mission_count(self, msg: Any, addr: Addr, now_s: float) -> None:
        self.replies(self.emu.server.on_count(self._key(msg, addr), msg.count, msg.mission_type, now_s))

    def _mission_item(self, msg: Any, addr: Addr, now_s: float) -> None:
        fields = {
            k: getattr(msg, k)
            for k in (
                "seq",
                "frame",
                "command",
                "current",
                "autocontinue",
                "param1",
                "param2",
                "param3",
                "param4",
                "x",
                "y",
                "z",
            )
        }
        if msg.get_type() == "MISSION_ITEM":  # legacy float lat/lon
            for k in ("x", "y"):
                v = float(fields[k])
                if fields["frame"] in GLOBAL_FRAMES:
                    fields[k] = deg_to_e7(v) if math.isfinite(v) else v
                else:
                    fields[k] = round(v) if math.isfinite(v) and abs(v) < 2**31 else 0
        self.replies(self.emu.server.on_item(self._key(msg, addr), fields, msg.mission_type, now_s))

    def _mission_request_list(self, msg: Any, addr: Addr, now_s: float) -> None:
        self.replies(self.emu.server.on_request_list(self._key(msg, addr), msg.mission_type))

    def _mission_request(self, msg: Any, addr: Addr, now_s: float) -> None:
        self.replies(self.emu.server.on_request(self._key(msg, addr), msg.seq, msg.mission_type))

    def _mission_clear_all(self, msg: Any, addr: Addr, now_s: float) -> None:
        self.replies(self.emu.server.on_clear(self._key(msg, addr), msg.mission_type))

    def _mission_ack(self, msg: Any, addr: Addr, now_s: float) -> None:
        self.replies(self.emu.server.on_ack(self._key(msg, addr), msg.type, msg.mission_type))

    def _mission_set_current(self, msg: Any, addr: Addr, now_s: float) -> None:
        self.emu.nav.set_current(msg.seq)
        self.emu.drain_events()

    # ----------------------------------------------------------- commands
    def _ack(self, command: int, result: int, msg: Any, addr: Addr) -> None:
        self.send_to(
            mavlink.MAVLink_command_ack_message(
                command=command,
                result=result,
                progress=0,
                result_param2=0,
                target_system=msg.get_srcSystem(),
                target_component=msg.get_srcComponent(),
            ),
            addr,
        )

    def _command(self, msg: Any, addr: Addr, now_s: float) -> None:
        emu = self.emu
        p = (msg.param1, msg.param2, msg.param3, msg.param4)
        if msg.get_type() == "COMMAND_INT":
            x, y = float(msg.x), float(msg.y)
            if msg.frame in GLOBAL_FRAMES:  # positions in degE7
                x, y = x / 1e7, y / 1e7
            p7 = (*p, x, y, msg.z)
        else:
            p7 = (*p, msg.param5, msg.param6, msg.param7)
        cmd = msg.command
        refused = emu.readiness.refusal(cmd, p7, now_s=now_s, mission_stored_s=emu.server.mission_stored_s)
        if refused is not None:  # a vehicle still booting, or a mission not yet valid (readiness.py)
            emu.nav.note(refused[1], 4)
            self._ack(cmd, refused[0], msg, addr)
            emu.drain_events()
            return
        out = emu.commands.handle(cmd, p7)
        self._ack(cmd, out.result, msg, addr)
        emu.log_event("command", command=cmd, p1=p7[0] if math.isfinite(p7[0]) else None, result=out.result)
        for mid in out.send:
            m = emu.telemetry.build(mid)
            if m is not None:
                self.send_to(m, addr)
        if out.interval is not None:
            emu.telemetry.set_interval(*out.interval)
        if cmd == CMD_DO_SET_MISSION_CURRENT and out.set_current:
            emu.nav.events.append(proto.Note("mission current set", 7, "set_current"))
            emu.send(emu.telemetry.mission_current())
        emu.drain_events()

    def _set_mode(self, msg: Any, addr: Addr, now_s: float) -> None:
        result = self.emu.commands.set_mode_message(msg.base_mode, msg.custom_mode)
        self._ack(_MSG_ID_SET_MODE, result, msg, addr)
        self.emu.drain_events()

    # -------------------------------------------------------------- params
    def _param_value(self, index: int, addr: Addr | None) -> None:
        params = self.emu.params
        name, value = params.get(index)
        self.emu.send(mavlink.MAVLink_param_value_message(param_id=name.encode(), param_value=float(value),
                                                          param_type=_PARAM_REAL32, param_count=len(params),
                                                          param_index=index), addr)

    def _param_request_list(self, msg: Any, addr: Addr, now_s: float) -> None:
        for i in range(len(self.emu.params)):
            self._param_value(i, addr)

    def _param_request_read(self, msg: Any, addr: Addr, now_s: float) -> None:
        params = self.emu.params
        if msg.param_index >= 0:
            i: int | None = msg.param_index if msg.param_index < len(params) else None
        else:
            params.reads.append(_param_name(msg.param_id))
            i = params.index_of(params.reads[-1])
        # Unknown names get no answer, as PX4 and ArduPilot do.
        if i is not None and not params.answer_later(i, addr, now_s):
            self._param_value(i, addr)

    def late_params(self, now_s: float) -> None:
        """Send the parameter answers a ``--param-delay-s`` profile held back, once due."""
        for index, addr in self.emu.params.due(now_s):
            self._param_value(index, addr)

    def _param_set(self, msg: Any, addr: Addr, now_s: float) -> None:
        params = self.emu.params
        name = _param_name(msg.param_id)
        params.set(name, float(msg.param_value))
        i = params.index_of(name)
        if i is not None:
            self._param_value(i, None)  # the new value goes to everyone, as autopilots broadcast it
            self.emu.log_event("param", name=name, value=params.get(i)[1])

    # ---------------------------------------------------------- other
    def _ftp(self, msg: Any, addr: Addr, now_s: float) -> None:
        """MAVLink FTP: there is no file system, so every open/list gets NAK FileNotFound."""
        payload = bytes(msg.payload)
        if len(payload) < 12:
            return
        seq = int.from_bytes(payload[0:2], "little")
        session, opcode = payload[2], payload[3]
        reply = bytearray(251)
        reply[0:2] = ((seq + 1) & 0xFFFF).to_bytes(2, "little")
        reply[2] = session
        reply[5] = opcode  # req_opcode
        if opcode in (_FTP_TERMINATE, _FTP_RESET):
            reply[3], reply[4] = _FTP_ACK, 0
        else:
            reply[3], reply[4], reply[12] = _FTP_NAK, 1, _FTP_ERR_FILE_NOT_FOUND
        self.send_to(
            mavlink.MAVLink_file_transfer_protocol_message(
                target_network=0,
                target_system=msg.get_srcSystem(),
                target_component=msg.get_srcComponent(),
                payload=list(reply),
            ),
            addr,
        )

    def _partial(self, msg: Any, addr: Addr, now_s: float) -> None:
        """Partial lists (an ArduPilot extension) are not offered: say so rather than stay silent."""
        ack = mavlink.MAVLink_mission_ack_message(
            target_system=msg.get_srcSystem(),
            target_component=msg.get_srcComponent(),
            type=int(proto.R.MAV_MISSION_UNSUPPORTED),
            mission_type=msg.mission_type,
        )
        self.send_to(ack, addr)

    def _ping(self, msg: Any, addr: Addr, now_s: float) -> None:
        if msg.target_system == 0:  # a ping request (MAVSDK sends one at connect): echo it back
            self.send_to(
                mavlink.MAVLink_ping_message(
                    time_usec=msg.time_usec,
                    seq=msg.seq,
                    target_system=msg.get_srcSystem(),
                    target_component=msg.get_srcComponent(),
                ),
                addr,
            )

    def _timesync(self, msg: Any, addr: Addr, now_s: float) -> None:
        if msg.tc1 == 0:  # a request: answer with our (simulated) clock in ns
            self.send_to(
                mavlink.MAVLink_timesync_message(tc1=max(1, int(self.emu.nav.sim_time_s * 1e9)), ts1=msg.ts1), addr
            )


def _param_name(raw: Any) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0]


__all__ = ["Dispatcher", "Peer"]
