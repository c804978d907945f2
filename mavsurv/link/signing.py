"""Installing a MAVLink 2 signing key on a vehicle (SETUP_SIGNING) over an open link.

SETUP_SIGNING carries the 32-byte key and an initial timestamp; the vehicle
answers nothing (common.xml), so :func:`setup_signing` sends it a few times,
switches its own side to the new key and waits for a HEARTBEAT signed with it:
only then is the key in place.  An all-zero key asks the vehicle to stop
signing.  The key crosses the link in clear: install it over a link nobody else
hears (a USB cable, loopback, or one already signed with the old key).
"""

from __future__ import annotations

import time

from mavsurv.errors import LinkError
from mavsurv.link.vehicle_link import VehicleLink
from mavsurv.wire.signing import KEY_BYTES, fingerprint, install, now_timestamp

#: SETUP_SIGNING copies sent (it is not acknowledged).
_COPIES = 3


def setup_signing(link: VehicleLink, key: bytes, *, timeout_s: float = 5.0) -> str:
    """Install ``key`` on the vehicle of ``link`` and switch the link to it; returns the key's fingerprint.

    Raises:
        LinkError: no HEARTBEAT signed with the new key within ``timeout_s``.
    """
    if len(key) != KEY_BYTES:
        raise ValueError(f"key of {len(key)} bytes not understood ({KEY_BYTES}).")
    conn = link._conn
    for _ in range(_COPIES):
        conn.mav.setup_signing_send(link.target_system, link.target_component, list(key), now_timestamp())
        time.sleep(0.05)
    off = not any(key)
    install(conn.mav, None if off else key)
    link._fast = False if not off else link._fast
    deadline = time.monotonic() + timeout_s
    link._drain()
    while time.monotonic() < deadline:
        hb = link.recv(["HEARTBEAT"], timeout_s=max(0.05, deadline - time.monotonic()))
        if hb is not None and (off or conn.mav.signing.goodsig_count > 0):
            return "off" if off else fingerprint(key)
    raise LinkError(f"signing setup at {link.address}: no HEARTBEAT signed with the new key within {timeout_s:g} s "
                    "(the vehicle did not take it: does it support MAVLink 2 signing?)")


__all__ = ["setup_signing"]
