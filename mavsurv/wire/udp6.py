"""UDP over IPv6 for pymavlink, which splits ``host:port`` on the colon and opens IPv4 sockets only
(``pymavlink/mavutil.py`` ``mavudp.__init__``).

:func:`udp6_connection` builds pymavlink's own ``mavudp`` on a loopback IPv4
placeholder, then swaps its socket for an IPv6 one bound or aimed where asked.
Everything else (parsing, ``write`` to the destination or to the clients heard,
``select`` on ``fd``) stays pymavlink's.  The resolved-address cache is primed
with the literal address, because ``mavudp.write`` would otherwise pass it to
``socket.gethostbyname``, which knows no IPv6 (and the send would be dropped).
"""

from __future__ import annotations

import socket
from typing import Any

from mavsurv.wire.dialect import mavutil


def udp6_connection(host: str, port: int, *, listen: bool, source_system: int, source_component: int) -> Any:
    """A pymavlink ``mavudp`` on an IPv6 socket: listening on ``[host]:port`` or sending to it.

    Raises:
        OSError: the socket cannot be opened or bound.
    """
    conn = mavutil.mavudp("127.0.0.1:0", input=listen, source_system=source_system,
                          source_component=source_component)
    conn.port.close()
    sock = socket.socket(socket.AF_INET6, socket.SOCK_DGRAM)
    try:
        if listen:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind((host, port))
        else:
            conn.destination_addr = (host, port)
            conn.resolved_destination_addr = host
        sock.setblocking(False)
    except OSError:
        sock.close()
        raise
    conn.port = sock
    conn.fd = sock.fileno()
    return conn
