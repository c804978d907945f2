"""MAVLink 2 message signing: keys, key files, and a stricter signature check than pymavlink's.

MAVLink 2 signs a frame with the first 6 bytes of SHA-256(key + header + payload
+ CRC + link id + 48-bit timestamp); the timestamp counts 10 µs units since
2015-01-01 and must grow per stream (link id, sysid, compid) so that a recorded
frame cannot be replayed (MAVLink devguide, guide/message_signing.md).

* :func:`key_from_passphrase`: SHA-256 of the passphrase, as MAVProxy's
  ``signing setup PASSPHRASE`` does (``MAVProxy/modules/mavproxy_signing.py``).
* :func:`read_key_file`: 32 raw bytes (or 64 hex digits); refused when the file
  can be read by group or others (the key is as good as a password).
* :func:`check_signature`: pymavlink 2.4.50 records a frame's timestamp for its
  stream *before* it checks the signature, so one forged frame with a far-future
  timestamp makes every later genuine frame of that stream look old (a denial of
  service).  This check verifies the signature first; it is installed on the
  emulator's parsers by :func:`install`.

Keys never go to logs or messages: only :func:`fingerprint` (8 hex digits of
SHA-256 of the key) may be shown.
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import os
import stat
import struct
import time
import types
from pathlib import Path
from typing import Any

from mavsurv.errors import InputError

KEY_BYTES = 32
#: 2015-01-01T00:00:00Z, the epoch of MAVLink signing timestamps.
EPOCH_UNIX_S = 1420070400
#: A new stream may start at most this far (10 µs units) behind our clock: one minute, as pymavlink.
NEW_STREAM_WINDOW = 6_000_000


def key_from_passphrase(passphrase: str) -> bytes:
    """The 32-byte key of a passphrase: SHA-256 of its UTF-8 bytes (MAVProxy ``signing setup``)."""
    if not passphrase:
        raise InputError("signing passphrase is empty")
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def read_key_file(path: str | Path) -> bytes:
    """Read a signing key file: 32 raw bytes or 64 hex digits; mode 0600 (or stricter) required.

    Raises:
        InputError: missing, unreadable, wrong size, or readable by group/others.
    """
    p = Path(path)
    try:
        st = p.stat()
        data = p.read_bytes()
    except OSError as exc:
        raise InputError(f"signing key file {p}: {exc.strerror or exc}") from None
    if os.name == "posix" and st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise InputError(f"signing key file {p}: permissions {stat.S_IMODE(st.st_mode):04o} let others read it; "
                         f"chmod 600 {p}")
    text = data.strip()
    if len(data) == KEY_BYTES:
        return data
    if len(text) == 2 * KEY_BYTES:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    raise InputError(f"signing key file {p}: expected {KEY_BYTES} bytes (or {2 * KEY_BYTES} hex digits), "
                     f"found {len(data)} bytes")


def write_key_file(path: str | Path, key: bytes) -> None:
    """Write ``key`` (32 raw bytes) to a new file created with mode 0600.

    An existing file is never overwritten (``O_EXCL``), and a write that fails
    (disk full, I/O error) removes the file it created: no half-written key.

    Raises:
        InputError: the file exists or cannot be created or written (one line naming it).
    """
    if len(key) != KEY_BYTES:
        raise ValueError(f"key of {len(key)} bytes not understood ({KEY_BYTES}).")
    try:
        fd = os.open(str(path), os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        raise InputError(f"{path}: exists; not overwriting a key") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot create the key file ({exc.strerror or exc})") from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(key)
            f.flush()
            os.fsync(f.fileno())
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(path)
        raise InputError(f"{path}: cannot write the key file ({exc.strerror or exc})") from None


def fingerprint(key: bytes) -> str:
    """8 hex digits naming a key without revealing it."""
    return hashlib.sha256(b"mavsurv-key-id" + key).hexdigest()[:8]


def now_timestamp() -> int:
    """The current signing timestamp (10 µs units since 2015-01-01)."""
    return int((max(time.time(), EPOCH_UNIX_S) - EPOCH_UNIX_S) * 100_000)


def check_signature(mav: Any, msgbuf: bytes | bytearray, src_system: int, src_component: int) -> bool:
    """Whether a signed frame's signature and timestamp are good (signature checked first).

    Args:
        mav: the pymavlink ``MAVLink`` parser whose ``signing`` state holds the key and the streams.
        msgbuf: the whole frame, signature block included.
        src_system: the frame's sysid.
        src_component: the frame's compid.
    """
    signing = mav.signing
    key = signing.secret_key
    if key is None or len(msgbuf) < 13:
        return False
    expected = hashlib.sha256(bytes(key) + bytes(msgbuf[:-6])).digest()[:6]
    if not hmac.compare_digest(expected, bytes(msgbuf[-6:])):
        return False
    link_id = msgbuf[-13]
    tlow, thigh = struct.unpack("<IH", bytes(msgbuf[-12:-6]))
    timestamp = tlow + (thigh << 32)
    stream = (link_id, src_system, src_component)
    last = signing.stream_timestamps.get(stream)
    if last is not None:
        if timestamp <= last:
            return False  # a replay, or a frame older than one already seen
    elif timestamp + NEW_STREAM_WINDOW < signing.timestamp:
        return False  # a new stream that starts over a minute in the past: a replay
    signing.stream_timestamps[stream] = timestamp
    signing.timestamp = max(signing.timestamp, timestamp)
    return True


def install(mav: Any, key: bytes | None, *, sign_outgoing: bool = True, state: Any = None) -> None:
    """Give a pymavlink parser the key (None: no signing) and the stricter check.

    Args:
        mav: a pymavlink ``MAVLink`` object.
        key: 32 bytes, or None to switch signing off.
        sign_outgoing: sign what this object packs.
        state: a ``MAVLinkSigning`` to share (one replay window for every peer's parser).
    """
    if state is not None:
        mav.signing = state
    signing = mav.signing
    if key is None:
        signing.secret_key = None
        signing.sign_outgoing = False
        return
    if len(key) != KEY_BYTES:
        raise ValueError(f"key of {len(key)} bytes not understood ({KEY_BYTES}).")
    signing.secret_key = bytes(key)
    signing.sign_outgoing = sign_outgoing
    signing.allow_unsigned_callback = None
    signing.timestamp = max(signing.timestamp, now_timestamp())
    mav.check_signature = types.MethodType(check_signature, mav)


__all__ = [
    "KEY_BYTES",
    "check_signature",
    "fingerprint",
    "install",
    "key_from_passphrase",
    "now_timestamp",
    "read_key_file",
    "write_key_file",
]
