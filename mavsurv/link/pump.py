"""The message pump under :class:`~mavsurv.link.vehicle_link.VehicleLink`: one connection, our heartbeat,
a filtered inbox.

It reads the pymavlink connection itself instead of ``recv_match``: over UDP one
blocking read per datagram, ended by the kernel after a short slice
(SO_RCVTIMEO), so deadlines hold to within :data:`READ_SLICE_S`; an item
request of an upload is recognised without pymavlink's parser
(:mod:`mavsurv.wire.frames`).  Every message from the vehicle updates the
vehicle state kept here (armed, custom mode, STATUSTEXT lines, the latest
message of each type) and goes to the registered listeners.
"""

from __future__ import annotations

import contextlib
import math
import socket
import struct
import sys
import time
from collections import deque
from collections.abc import Callable, Iterable
from typing import Any

from mavsurv.errors import LinkError
from mavsurv.link.health import LinkHealth
from mavsurv.wire import frames
from mavsurv.wire.dialect import mavlink, mavutil
from mavsurv.wire.udp6 import udp6_connection


def open_connection(addr: Any, source_system: int, source_component: int) -> Any:
    """A pymavlink connection for an :class:`~mavsurv.link.address.Address` (IPv6 UDP through
    :mod:`mavsurv.wire.udp6`, serial at its baud rate), without pymavlink's reconnecting.

    Raises:
        LinkError: the port cannot be opened.
    """
    try:
        if addr.ipv6:
            return udp6_connection(addr.host, addr.port, listen=addr.kind == "udpin",
                                   source_system=source_system, source_component=source_component)
        if addr.kind == "serial":
            return mavutil.mavlink_connection(addr.host, baud=addr.port, source_system=source_system,
                                              source_component=source_component, autoreconnect=False)
        return mavutil.mavlink_connection(addr.url, source_system=source_system, source_component=source_component,
                                          retries=1, autoreconnect=False)
    except OSError as exc:
        raise LinkError(f"cannot open {addr}: {exc.strerror or exc}") from None


def send_gcs_heartbeat(conn: Any) -> None:
    """Our ground-station HEARTBEAT (MAV_TYPE_GCS, no autopilot, active)."""
    conn.mav.heartbeat_send(type=mavlink.MAV_TYPE_GCS, autopilot=mavlink.MAV_AUTOPILOT_INVALID,
                            base_mode=0, custom_mode=0, system_status=mavlink.MAV_STATE_ACTIVE)


class MessagePump:
    """A pymavlink connection to one vehicle with our GCS heartbeat and a filtered inbox.

    Attributes:
        address: the peer, for messages ("udp 127.0.0.1:14540").
        target_system: the vehicle's sysid (0 until its HEARTBEAT was heard).
        target_component: the vehicle's compid.
        armed: the vehicle's last HEARTBEAT said armed.
        custom_mode: the vehicle's last HEARTBEAT custom_mode.
        statustexts: the vehicle's latest STATUSTEXT lines (chunks joined, trailing whitespace stripped).
    """

    def __init__(self, conn: Any, address: str, heartbeat_period_s: float = 1.0) -> None:
        self._conn = conn
        self.address = address
        self.heartbeat_period_s = heartbeat_period_s
        self.target_system = 0
        self.target_component = 0
        self.vehicle_type = 0
        self.armed = False
        self.custom_mode = 0
        self.statustexts: deque[str] = deque(maxlen=20)
        #: STATUSTEXT messages heard (a counter: the deque stops growing at its maxlen).
        self.statustexts_seen = 0
        self._statustext_chunk: tuple[int, int] | None = None  # (id, chunk_seq) of the last chunk
        self._statustext_raw = ""
        self._last_hb_sent = -math.inf
        self._listeners: list[Callable[[Any], None]] = []
        self._queue: deque[Any] = deque()
        self._latest: dict[str, Any] = {}
        # Hand-framed requests/items only over datagram links without MAVLink signing.
        self._udp = isinstance(conn, mavutil.mavudp) and not getattr(conn, "broadcast", False)
        self._fast = self._udp and not conn.mav.signing.sign_outgoing
        self._slice_s = READ_SLICE_S if self._udp and _set_read_slice(conn.port, READ_SLICE_S) else 0.0
        self._framer = frames.Framer(conn.mav)
        self.health = LinkHealth()  # replies from other sysids, reboots, heartbeat gaps
        self._refused_since: float | None = None  # first "port unreachable" since the last datagram received
        self._watching = False
        #: Told every HEARTBEAT heard, of any sysid (an open discovery window), or None.
        self.watch_heartbeats: Callable[[Any], None] | None = None

    def close(self) -> None:
        """Close the connection."""
        with contextlib.suppress(OSError):  # closing a socket the OS already dropped is harmless
            self._conn.close()

    # -- "port unreachable": nothing listens where we send ---------------------------
    def watch_refusals(self, on: bool) -> bool:
        """Have the kernel report our datagrams refused by the peer's host ("port unreachable").

        Linux reports ICMP errors on an unconnected UDP socket only with ``IP_RECVERR``,
        and then also queues each one; so this is on only while waiting for the first
        HEARTBEAT, and the queue is emptied when it is switched off.  Only an IPv4
        ``--udp`` link (we send first) can see refusals.

        Returns:
            Whether refusals are now watched.
        """
        recverr = getattr(socket, "IP_RECVERR", 11 if sys.platform.startswith("linux") else None)
        conn = self._conn
        if recverr is None or not self._udp or conn.udp_server or conn.port.family != socket.AF_INET:
            return False
        try:
            conn.port.setsockopt(socket.IPPROTO_IP, recverr, 1 if on else 0)
        except OSError:
            return False
        self._watching = on
        if not on:
            self._refused_since = None
            self._drain_errors()
        return on

    def refused_for_s(self, now: float) -> float | None:
        """How long our datagrams have been refused with nothing received since (None: not refused)."""
        return None if self._refused_since is None else now - self._refused_since

    def _note_refused(self) -> None:
        if self._refused_since is None:
            self._refused_since = time.monotonic()
        self._drain_errors()

    def _drain_errors(self) -> None:
        """Empty the socket's error queue (IP_RECVERR keeps every ICMP error until read)."""
        flags = getattr(socket, "MSG_ERRQUEUE", 0)
        if not flags:
            return
        for _ in range(1000):
            try:
                self._conn.port.recvmsg(512, 512, flags | socket.MSG_DONTWAIT)
            except OSError:
                return

    # -- message pump -----------------------------------------------------------
    def add_listener(self, fn: Callable[[Any], None]) -> None:
        """Call ``fn(msg)`` for every message from the vehicle (e.g. to collect telemetry)."""
        self._listeners.append(fn)

    def remove_listener(self, fn: Callable[[Any], None]) -> None:
        """Stop calling ``fn``."""
        self._listeners.remove(fn)

    def _heartbeat_tick(self, now: float) -> None:
        if now - self._last_hb_sent >= self.heartbeat_period_s:
            self._last_hb_sent = now
            send_gcs_heartbeat(self._conn)

    def _note_heartbeat(self, msg: Any) -> None:
        self.armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        self.vehicle_type = int(msg.type)
        self.custom_mode = msg.custom_mode

    def _note_statustext(self, msg: Any) -> None:
        """Keep a STATUSTEXT line, joining chunks (PX4 splits texts over 50 characters, facts §1.6b).

        Chunks of one text share a non-zero ``id`` and count up in ``chunk_seq``; the
        line kept so far is extended in place, so a lost last chunk still leaves the
        rest readable.  Trailing whitespace (PX4 often ends in a tab) is stripped.
        """
        text = str(msg.text).split("\x00", 1)[0]
        text_id = int(getattr(msg, "id", 0) or 0)
        chunk = int(getattr(msg, "chunk_seq", 0) or 0)
        last = self._statustext_chunk
        if text_id and chunk > 0 and last is not None and last[0] == text_id and chunk == last[1] + 1 \
                and self.statustexts:
            self._statustext_raw += text
            self.statustexts[-1] = self._statustext_raw.rstrip()
        else:
            self._statustext_raw = text
            self.statustexts.append(text.rstrip())
        self._statustext_chunk = (text_id, chunk) if text_id else None
        self.statustexts_seen += 1

    def _accept(self, msg: Any) -> bool:
        """Whether a message is from our vehicle (before connecting: any) and meant for us."""
        if msg.get_type() == "BAD_DATA":
            return False
        self.health.note(msg, (self.target_system, self.target_component))
        if self.watch_heartbeats is not None and msg.get_type() == "HEARTBEAT":
            self.watch_heartbeats(msg)
        if self.target_system and (
            msg.get_srcSystem() != self.target_system or msg.get_srcComponent() != self.target_component
        ):
            return False
        ts = getattr(msg, "target_system", 0)
        if ts not in (0, self._conn.source_system):
            return False
        if self.target_system:
            kind = msg.get_type()
            self._latest[kind] = msg
            if kind == "HEARTBEAT":
                self._note_heartbeat(msg)
            elif kind == "STATUSTEXT":
                self._note_statustext(msg)
            for fn in self._listeners:
                fn(msg)
        return True

    def _read(self, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` for data and parse what came into the queue; False if nothing came.

        A thin pump instead of pymavlink's ``recv_match``: over UDP one datagram per
        call straight from the socket (one wait + one read in C), a vehicle's item
        request recognised without pymavlink's parser (see :mod:`mavsurv.wire.frames`)
        — this is what keeps a 500-item upload quick.  Other links use pymavlink's
        ``select`` + ``recv`` + ``parse_buffer``.
        """
        conn = self._conn
        if self._udp:
            sock = conn.port
            try:
                if timeout_s <= 0:
                    data, addr = sock.recvfrom(65535, socket.MSG_DONTWAIT)
                elif self._slice_s:
                    # a blocking read that the kernel ends after one slice: one system call
                    data, addr = sock.recvfrom(65535)
                else:
                    sock.settimeout(timeout_s)
                    data, addr = sock.recvfrom(65535)
            except (TimeoutError, BlockingIOError, InterruptedError):
                return False
            except ConnectionRefusedError:  # ICMP port unreachable from an earlier send
                self._note_refused()
                return False
            self._refused_since = None  # something answers there
            if conn.udp_server:  # keep pymavlink's peer list, so replies go to whoever spoke
                conn.clients.add(addr)
                conn.clients_last_alive[addr] = time.time()
            mav = conn.mav
            fast = frames.parse_request(data) if self._fast and mav.buf_len() == 0 else None
            if fast is not None:
                self._queue.append(fast)
                return True
            msgs = mav.parse_buffer(data)
            if msgs:
                self._queue.extend(msgs)
            return True
        if not conn.select(max(timeout_s, 0.0)):
            return False
        data = conn.recv()
        if not data:
            return False
        if conn.first_byte:
            conn.auto_mavlink_version(data)
        msgs = conn.mav.parse_buffer(data)
        if msgs:
            self._queue.extend(msgs)
        return True

    def _recv(self, deadline: float, types: frozenset[str] | None) -> Any:
        """The next accepted message of one of ``types`` before ``deadline`` (monotonic), else None."""
        queue = self._queue
        while True:
            while queue:
                msg = queue.popleft()
                if self._accept(msg) and (types is None or msg.get_type() in types):
                    return msg
            now = time.monotonic()
            self._heartbeat_tick(now)
            remaining = deadline - now
            if remaining <= 0:
                return None
            try:
                self._read(min(remaining, 0.2))
            except (OSError, ConnectionError) as exc:
                raise LinkError(f"link to {self.address} failed: {exc}") from None

    def _next_request_fast(self, deadline: float, types: frozenset[str]) -> Any:
        """:meth:`_recv` for the upload loop over UDP: an item request straight off the socket.

        Everything that is not a request from our vehicle to us goes through the
        general path (:meth:`_accept`, listeners, the queue) as before.
        """
        conn = self._conn
        sock = conn.port
        mav = conn.mav
        vehicle = (self.target_system, self.target_component)
        ours = (0, conn.source_system)
        while True:
            if self._queue:
                return self._recv(deadline, types)
            now = time.monotonic()
            if now - self._last_hb_sent >= self.heartbeat_period_s:
                self._heartbeat_tick(now)
            if now >= deadline:
                return None
            try:
                data, addr = sock.recvfrom(65535)
            except (TimeoutError, BlockingIOError, InterruptedError, ConnectionRefusedError):
                continue
            except OSError as exc:
                raise LinkError(f"link to {self.address} failed: {exc}") from None
            if conn.udp_server:
                conn.clients.add(addr)
                conn.clients_last_alive[addr] = time.time()
            req = frames.parse_request(data) if mav.buf_len() == 0 else None
            if req is not None and (req.src_system, req.src_component) == vehicle and req.target_system in ours:
                for fn in self._listeners:
                    fn(req)
                return req
            if req is not None:
                self.health.note(req, vehicle)
                continue  # a request meant for someone else
            msgs = mav.parse_buffer(data)
            if msgs:
                self._queue.extend(msgs)

    def recv(self, types: Iterable[str] | None = None, timeout_s: float = 1.0) -> Any:
        """The next message from the vehicle of one of ``types`` (all when None), or None after ``timeout_s``."""
        return self._recv(time.monotonic() + timeout_s, frozenset(types) if types is not None else None)

    def _drain(self) -> None:
        """Consume what is already queued, so stale replies of an earlier transaction are not taken as answers."""
        for _ in range(10000):  # bounded: a vehicle flooding us cannot stall the caller
            while self._queue:
                self._accept(self._queue.popleft())
            if not self._read(0.0):
                return

    def latest(self, msg_type: str) -> Any:
        """The last message of a type heard from the vehicle, or None."""
        return self._latest.get(msg_type)

    def _ids(self) -> dict[str, int]:
        return {"target_system": self.target_system, "target_component": self.target_component}

    # -- mission protocol -------------------------------------------------------


READ_SLICE_S = 0.02
"""Longest single blocking read on a UDP link: deadlines are met to within this."""


def _set_read_slice(sock: socket.socket, slice_s: float) -> bool:
    """Make ``sock`` blocking with a kernel receive timeout (SO_RCVTIMEO); False where unsupported."""
    try:
        sec = int(slice_s)
        usec = round((slice_s - sec) * 1e6)
        sock.setblocking(True)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, struct.pack("ll", sec, usec))
    except (OSError, struct.error):
        sock.setblocking(False)
        return False
    return True
