"""Vehicle addresses as given on the command line, and the pymavlink URL each one means.

Three forms, named from *our* side of the link:

* ``--udp HOST:PORT``: the vehicle listens on HOST:PORT and we send first
  (pymavlink ``udpout:``; e.g. PX4 SITL's 14540, or MAVProxy ``--out udpin:...``).
* ``--udpin [HOST:]PORT``: we listen and the vehicle sends to us (pymavlink
  ``udpin:``; e.g. a vehicle or MAVProxy ``--out udp:...`` that streams to 14550).
  HOST defaults to ``0.0.0.0``.
* ``--tcp HOST:PORT``: we connect to a TCP server (ArduPilot SITL's 5760).

A malformed address raises :class:`~mavsurv.errors.AddressError` (exit code 2).

>>> parse_address("udp", "127.0.0.1:14540").url
'udpout:127.0.0.1:14540'
>>> parse_address("udpin", "14550").url
'udpin:0.0.0.0:14550'
"""

from __future__ import annotations

import re
import socket
from dataclasses import dataclass
from typing import Literal

from mavsurv.errors import AddressError

Kind = Literal["udp", "udpin", "tcp"]
KINDS: tuple[str, ...] = ("udp", "udpin", "tcp")

_URL_SCHEME = {"udp": "udpout", "udpin": "udpin", "tcp": "tcp"}
_SCHEME_KIND = {"udpout": "udp", "udpin": "udpin", "tcp": "tcp", "udp": "udpin"}

# A host name (RFC 1123 labels) or a dotted IPv4 address; IPv6 is not offered
# because pymavlink's "host:port" splitting cannot carry it.
_LABEL = r"[A-Za-z0-9](?:[A-Za-z0-9-]{0,61}[A-Za-z0-9])?"
_HOST_RE = re.compile(rf"^(?=.{{1,253}}$){_LABEL}(?:\.{_LABEL})*$")
_IPV4_RE = re.compile(r"^\d{1,3}(?:\.\d{1,3}){3}$")


@dataclass(frozen=True, slots=True, kw_only=True)
class Address:
    """A vehicle address.

    Args:
        kind: ``"udp"`` (we send to a listening vehicle), ``"udpin"`` (we listen)
            or ``"tcp"`` (we connect).
        host: host name or IPv4 address.
        port: port number, 1..65535.
    """

    kind: Kind
    host: str
    port: int

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"address kind {self.kind!r} not understood.")
        if not 1 <= self.port <= 65535:
            raise ValueError(f"port {self.port} not understood.")
        _check_host(self.host, f"{self.kind} address")

    @property
    def url(self) -> str:
        """The pymavlink connection string, e.g. ``udpout:127.0.0.1:14540``."""
        return f"{_URL_SCHEME[self.kind]}:{self.host}:{self.port}"

    def __str__(self) -> str:
        return f"{self.kind} {self.host}:{self.port}"


def _check_host(host: str, what: str) -> None:
    if _IPV4_RE.match(host):
        if any(int(part) > 255 for part in host.split(".")):
            raise AddressError(f"{what}: {host!r} is not a valid IPv4 address")
        return
    if not _HOST_RE.match(host) or host.replace(".", "").isdigit():
        raise AddressError(f"{what}: {host!r} is not a valid host name")


def _parse_port(text: str, what: str, whole: str) -> int:
    if not text.isdigit():
        raise AddressError(f"{what} {whole!r}: port {text!r} is not a number (expected HOST:PORT)")
    port = int(text)
    if not 1 <= port <= 65535:
        raise AddressError(f"{what} {whole!r}: port {port} is outside 1..65535")
    return port


def parse_address(kind: str, text: str) -> Address:
    """Parse the value of ``--udp``, ``--udpin`` or ``--tcp``.

    Args:
        kind: ``"udp"``, ``"udpin"`` or ``"tcp"``.
        text: ``HOST:PORT`` (``udpin`` also takes a bare ``PORT``).

    Returns:
        The address.

    Raises:
        AddressError: the text is not a usable address.
    """
    if kind not in KINDS:
        raise AddressError(f"address kind {kind!r} not understood (expected one of {', '.join(KINDS)})")
    what = f"--{kind}"
    raw = text.strip()
    if not raw:
        raise AddressError(f"{what}: empty address (expected HOST:PORT)")
    if ":" not in raw:
        if kind == "udpin":
            return Address(kind="udpin", host="0.0.0.0", port=_parse_port(raw, what, text))
        raise AddressError(f"{what} {text!r}: expected HOST:PORT")
    host, _, port_text = raw.rpartition(":")
    if not host:
        if kind == "udpin":
            host = "0.0.0.0"
        else:
            raise AddressError(f"{what} {text!r}: missing host (expected HOST:PORT)")
    port = _parse_port(port_text, what, text)
    _check_host(host, f"{what} {text!r}")
    return Address(kind=kind, host=host, port=port)  # type: ignore[arg-type]


def parse_url(url: str) -> Address:
    """Parse a pymavlink-style URL (``udpout:H:P``, ``udpin:H:P``, ``tcp:H:P``) into an Address.

    >>> str(parse_url("tcp:127.0.0.1:5760"))
    'tcp 127.0.0.1:5760'
    """
    scheme, sep, rest = url.partition(":")
    if not sep or scheme not in _SCHEME_KIND:
        raise AddressError(f"connection {url!r} not understood (expected udpout:, udpin: or tcp: HOST:PORT)")
    return parse_address(_SCHEME_KIND[scheme], rest)


def from_options(udp: str | None, udpin: str | None, tcp: str | None) -> Address:
    """The one address given by the mutually exclusive CLI options.

    Raises:
        AddressError: none or more than one was given, or the one given is malformed.
    """
    given = [(k, v) for k, v in (("udp", udp), ("udpin", udpin), ("tcp", tcp)) if v is not None]
    if not given:
        raise AddressError("no vehicle address: give one of --udp HOST:PORT, --udpin [HOST:]PORT, --tcp HOST:PORT")
    if len(given) > 1:
        raise AddressError(f"give only one vehicle address, got {', '.join('--' + k for k, _ in given)}")
    kind, text = given[0]
    return resolve(parse_address(kind, text))


def resolve(address: Address) -> Address:
    """Check that the address's host name resolves (a typo is an input error, not a timeout).

    Raises:
        AddressError: the host name does not resolve.
    """
    if _IPV4_RE.match(address.host):
        return address
    try:
        socket.getaddrinfo(address.host, address.port, family=socket.AF_INET)
    except OSError:
        raise AddressError(f"--{address.kind} {address.host}:{address.port}: host {address.host!r} "
                           "does not resolve") from None
    return address
