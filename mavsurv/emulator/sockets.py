"""The emulator's UDP sockets: bind one, drain what waits on it (one vehicle's, or a fleet's shared one),
and pack the frames that go out on them.
"""

from __future__ import annotations

import socket
from typing import Any


def bind_udp(host: str, port: int) -> socket.socket:
    """A non-blocking UDP socket bound to ``host:port`` (0: ephemeral).

    Raises:
        OSError: the address cannot be bound (nothing is left open then).
    """
    sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
    except OSError:
        sock.close()
        raise
    sock.setblocking(False)
    return sock


def receive(sock: socket.socket) -> list[tuple[bytes, Any]]:
    """The datagrams waiting on ``sock`` (at most 512)."""
    out: list[tuple[bytes, Any]] = []
    for _ in range(512):
        try:
            out.append(sock.recvfrom(65535))
        except (BlockingIOError, InterruptedError):
            break
        except (ConnectionRefusedError, ConnectionResetError):
            continue  # an ICMP "port unreachable" from a peer that went away; more may wait
        except OSError:
            break
    return out


def pack_next(msg: Any, packer: Any) -> bytes:
    """``msg`` packed by the pymavlink ``packer``, whose sequence number then moves on (+1 per message).

    The MAVLink C library's ``mavlink_finalize_message_buffer`` (used by PX4 and ArduPilot) counts
    ``current_tx_seq`` up once per message on a channel; pymavlink's ``pack`` alone leaves it alone.
    """
    data = bytes(msg.pack(packer))
    packer.seq = (packer.seq + 1) % 256
    return data


__all__ = ["bind_udp", "pack_next", "receive"]
