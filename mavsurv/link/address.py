"""Vehicle addresses as given on the command line, and the pymavlink URL each one means.

Three forms, named from *our* side of the link:

* ``--udp HOST:PORT``: the vehicle listens on HOST:PORT and we send first
  (pymavlink ``udpout:``; e.g. PX4 SITL's 14540, or MAVProxy ``--out udpin:...``).
* ``--udpin [HOST:]PORT``: we listen and the vehicle sends to us (pymavlink
  ``udpin:``; e.g. a vehicle or MAVProxy ``--out udp:...`` that streams to 14550).
  HOST defaults to ``0.0.0.0``.
* ``--tcp HOST:PORT``: we connect to a TCP server (ArduPilot SITL's 5760).
* ``--serial DEVICE[:BAUD]``: a serial port (telemetry radio, USB), 57600 baud by default.

IPv6 addresses go in brackets, ``--udp [::1]:14550`` (UDP only: pymavlink's
own UDP and TCP links are IPv4, so :mod:`mavsurv.wire.udp6` carries UDP over IPv6).

One syntax for every command: each option also takes pymavlink's prefixed form of
the same direction, so what the emulator's banner, MAVProxy or a pymavlink script
shows can be pasted as it is: ``--udp udpout:H:P``, ``--udpin udpin:H:P``,
``--tcp tcp:H:P``; ``check --vehicle`` (one string, no option to say the kind)
takes ``H:P`` (as ``--udp``) or any of these prefixed forms (:func:`parse_vehicle`).
A prefix of the other direction (``--udp udpin:...``), pymavlink's ambiguous
``udp:`` (it means *listen* there) and MAVSDK's ``udpin://`` forms are refused,
with the option to write instead.

A malformed address raises :class:`~mavsurv.errors.AddressError` (exit code 2).

>>> parse_address("udp", "127.0.0.1:14540").url
'udpout:127.0.0.1:14540'
>>> parse_address("udpin", "14550").url
'udpin:0.0.0.0:14550'
>>> str(parse_address("udp", "[::1]:14550"))
'udp [::1]:14550'
>>> parse_address("serial", "/dev/ttyUSB0:115200").url
'/dev/ttyUSB0'
>>> parse_address("udp", "udpout:127.0.0.1:14540") == parse_address("udp", "127.0.0.1:14540")
True
>>> str(parse_vehicle("tcp:127.0.0.1:5760")), str(parse_vehicle("127.0.0.1:14540"))
('tcp 127.0.0.1:5760', 'udp 127.0.0.1:14540')
"""

from __future__ import annotations

import ipaddress
import re
import socket
from dataclasses import dataclass
from typing import Literal

from mavsurv.errors import AddressError

Kind = Literal["udp", "udpin", "tcp", "serial"]
KINDS: tuple[str, ...] = ("udp", "udpin", "tcp", "serial")
DEFAULT_BAUD = 57600
"""Serial speed when ``--serial`` gives none (SiK telemetry radios' default)."""
BAUDS = (1200, 2400, 4800, 9600, 19200, 38400, 57600, 111100, 115200, 230400, 256000, 460800, 500000, 921600,
         1000000, 1500000, 2000000)

_URL_SCHEME = {"udp": "udpout", "udpin": "udpin", "tcp": "tcp"}
_SCHEME_KIND = {"udpout": "udp", "udpin": "udpin", "tcp": "tcp", "udp": "udpin"}
#: The pymavlink prefixes a command-line address may carry, and the option each one goes with.
_PREFIX_KIND = {"udpout": "udp", "udpin": "udpin", "tcp": "tcp"}
_PREFIX_MEANS = {"udp": "send to HOST:PORT, where the peer listens", "udpin": "listen on HOST:PORT",
                 "tcp": "connect to a TCP server"}
_MAVSDK_RE = re.compile(r"^([A-Za-z]+)://")

# A host name (RFC 1123 labels), a dotted IPv4 address, or (in brackets) an IPv6 address.
_LABEL = r"[A-Za-z0-9](?:[A-Za-z0-9-]{0,61}[A-Za-z0-9])?"
_HOST_RE = re.compile(rf"^(?=.{{1,253}}$){_LABEL}(?:\.{_LABEL})*$")
_IPV4_RE = re.compile(r"^\d{1,3}(?:\.\d{1,3}){3}$")


@dataclass(frozen=True, slots=True, kw_only=True)
class Address:
    """A vehicle address.

    Args:
        kind: ``"udp"`` (we send to a listening vehicle), ``"udpin"`` (we listen),
            ``"tcp"`` (we connect) or ``"serial"``.
        host: host name, IPv4 or IPv6 address (no brackets); for ``serial`` the device path.
        port: port number, 1..65535; for ``serial`` the baud rate.
    """

    kind: Kind
    host: str
    port: int

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"address kind {self.kind!r} not understood.")
        if self.kind == "serial":
            if not self.host or self.port not in BAUDS:
                raise ValueError(f"serial device {self.host!r} at {self.port} baud not understood.")
            return
        if not 1 <= self.port <= 65535:
            raise ValueError(f"port {self.port} not understood.")
        _check_host(self.host, f"{self.kind} address")

    @property
    def ipv6(self) -> bool:
        """Whether the host is an IPv6 address."""
        return self.kind != "serial" and ":" in self.host

    @property
    def url(self) -> str:
        """The pymavlink connection string, e.g. ``udpout:127.0.0.1:14540`` (for serial: the device)."""
        if self.kind == "serial":
            return self.host
        return f"{_URL_SCHEME[self.kind]}:{self._hostport}"

    @property
    def _hostport(self) -> str:
        return f"[{self.host}]:{self.port}" if self.ipv6 else f"{self.host}:{self.port}"

    def silence_hint(self) -> str:
        """What to check when no vehicle answers at this address (the end of a timeout message).

        >>> parse_address("udp", "127.0.0.1:14540").silence_hint()
        'check the address and port: does a vehicle listen at 127.0.0.1:14540? (mavsurv emulate prints its port)'
        """
        if self.kind == "serial":
            return f"check the device and its baud rate (now {self.port}; --serial DEVICE:BAUD)"
        if self.kind == "udpin":
            return f"check the port: does the vehicle send to {self._hostport}? (or use --udp if it listens)"
        if self.kind == "tcp":
            return f"check the address and port: is the vehicle's TCP server at {self._hostport}?"
        return (f"check the address and port: does a vehicle listen at {self._hostport}? "
                "(mavsurv emulate prints its port)")

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"serial {self.host} at {self.port} baud"
        return f"{self.kind} {self._hostport}"


def _check_host(host: str, what: str) -> None:
    if ":" in host:
        try:
            ipaddress.IPv6Address(host)
        except ValueError:
            raise AddressError(f"{what}: {host!r} is not a valid IPv6 address") from None
        return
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


def parse_address(kind: str, text: str, option: str | None = None) -> Address:
    """Parse the value of ``--udp``, ``--udpin`` or ``--tcp``.

    Args:
        kind: ``"udp"``, ``"udpin"`` or ``"tcp"``.
        text: ``HOST:PORT`` (``udpin`` also takes a bare ``PORT``), optionally with the pymavlink
            prefix of the same kind (``udpout:``, ``udpin:``, ``tcp:``).
        option: the option's name in messages (default ``--KIND``).

    Returns:
        The address.

    Raises:
        AddressError: the text is not a usable address.
    """
    if kind not in KINDS:
        raise AddressError(f"address kind {kind!r} not understood (expected one of {', '.join(KINDS)})")
    what = option or f"--{kind}"
    raw = text.strip()
    if not raw:
        raise AddressError(f"{what}: empty address (expected HOST:PORT)")
    if kind == "serial":
        return _parse_serial(raw, text)
    raw = _strip_prefix(kind, raw, what, text)
    if raw.startswith("["):
        host6, sep, rest = raw[1:].partition("]")
        if not sep or not rest.startswith(":"):
            raise AddressError(f"{what} {text!r}: expected [IPV6]:PORT")
        if kind == "tcp":
            raise AddressError(f"{what} {text!r}: IPv6 is offered for UDP only (pymavlink's TCP link is IPv4)")
        port = _parse_port(rest[1:], what, text)
        _check_host(host6, f"{what} {text!r}")
        return Address(kind=kind, host=host6, port=port)  # type: ignore[arg-type]
    if ":" not in raw:
        if kind == "udpin":
            return Address(kind="udpin", host="0.0.0.0", port=_parse_port(raw, what, text))
        raise AddressError(f"{what} {text!r}: expected HOST:PORT")
    host, _, port_text = raw.rpartition(":")
    if ":" in host:
        raise AddressError(f"{what} {text!r}: write an IPv6 address in brackets, e.g. [::1]:14550")
    if not host:
        if kind == "udpin":
            host = "0.0.0.0"
        else:
            raise AddressError(f"{what} {text!r}: missing host (expected HOST:PORT)")
    port = _parse_port(port_text, what, text)
    _check_host(host, f"{what} {text!r}")
    return Address(kind=kind, host=host, port=port)  # type: ignore[arg-type]


def _prefix(raw: str) -> str | None:
    """The scheme of ``scheme:rest`` when it is one of pymavlink's (``udpout``, ``udpin``, ``tcp``, ``udp``)."""
    scheme, sep, _ = raw.partition(":")
    return scheme.lower() if sep and scheme.lower() in (*_PREFIX_KIND, "udp") else None


def _strip_prefix(kind: str, raw: str, what: str, text: str) -> str:
    """``raw`` without a pymavlink prefix of ``kind``'s direction; any other prefix is refused with a hint."""
    mavsdk = _MAVSDK_RE.match(raw)
    if mavsdk:
        raise AddressError(f"{what} {text!r}: MAVSDK's {mavsdk.group(1)}:// form is not used here; "
                           f"write {what} HOST:PORT ({_PREFIX_MEANS[kind]})")
    scheme = _prefix(raw)
    if scheme is None:
        return raw
    rest = raw[len(scheme) + 1:]
    if scheme == "udp":
        raise AddressError(f"{what} {text!r}: 'udp:' is ambiguous (pymavlink listens there, MAVProxy's --out "
                           f"sends there); write --udp {rest} to send to a vehicle that listens, or --udpin {rest} "
                           "to listen for one")
    if _PREFIX_KIND[scheme] != kind:
        other = _PREFIX_KIND[scheme]
        raise AddressError(f"{what} {text!r}: {scheme}: means {_PREFIX_MEANS[other]}; write --{other} {rest} "
                           f"({what} is to {_PREFIX_MEANS[kind]})")
    return rest


def parse_vehicle(text: str, default_kind: str = "udp", option: str = "--vehicle") -> Address:
    """An address given as one string (``check --vehicle``): ``HOST:PORT`` as ``--{default_kind}``,
    or a pymavlink-prefixed ``udpout:``/``udpin:``/``tcp:HOST:PORT`` (the prefix names the kind).

    Raises:
        AddressError: the text is not a usable address (the same messages as :func:`parse_address`).
    """
    raw = text.strip()
    scheme = _prefix(raw)
    if scheme == "udp":
        rest = raw[4:]
        raise AddressError(f"{option} {text!r}: 'udp:' is ambiguous (pymavlink listens there, MAVProxy's --out "
                           f"sends there); write {rest} or udpout:{rest} to send to a vehicle that listens, "
                           f"or udpin:{rest} to listen for one")
    kind = _PREFIX_KIND[scheme] if scheme is not None else default_kind
    return parse_address(kind, text, option)


def _parse_serial(raw: str, text: str) -> Address:
    device, sep, baud_text = raw.rpartition(":")
    if not sep or not baud_text.isdigit():
        device, baud = raw, DEFAULT_BAUD
    else:
        baud = int(baud_text)
        if baud not in BAUDS:
            raise AddressError(f"--serial {text!r}: {baud} baud is not a standard rate "
                               f"({', '.join(map(str, BAUDS))})")
    if not device:
        raise AddressError(f"--serial {text!r}: missing device (expected DEVICE[:BAUD], e.g. /dev/ttyUSB0:57600)")
    return Address(kind="serial", host=device, port=baud)


def parse_url(url: str) -> Address:
    """Parse a pymavlink-style URL (``udpout:H:P``, ``udpin:H:P``, ``tcp:H:P``) into an Address.

    >>> str(parse_url("tcp:127.0.0.1:5760"))
    'tcp 127.0.0.1:5760'
    """
    scheme, sep, rest = url.partition(":")
    if not sep or scheme not in _SCHEME_KIND:
        raise AddressError(f"connection {url!r} not understood (expected udpout:, udpin: or tcp: HOST:PORT)")
    return parse_address(_SCHEME_KIND[scheme], rest)


def from_options(udp: str | None, udpin: str | None, tcp: str | None, serial: str | None = None) -> Address:
    """The one address given by the mutually exclusive CLI options.

    Raises:
        AddressError: none or more than one was given, or the one given is malformed.
    """
    given = [(k, v) for k, v in (("udp", udp), ("udpin", udpin), ("tcp", tcp), ("serial", serial)) if v is not None]
    if not given:
        raise AddressError("no vehicle address: give one of --udp HOST:PORT, --udpin [HOST:]PORT, --tcp HOST:PORT, "
                           "--serial DEVICE[:BAUD]")
    if len(given) > 1:
        raise AddressError(f"give only one vehicle address, got {', '.join('--' + k for k, _ in given)}")
    kind, text = given[0]
    return resolve(parse_address(kind, text))


def resolve(address: Address) -> Address:
    """Check that the address's host name resolves (a typo is an input error, not a timeout).

    Raises:
        AddressError: the host name does not resolve.
    """
    if address.kind == "serial":
        import os

        if not os.path.exists(address.host):
            raise AddressError(f"--serial {address.host}: no such device")
        return address
    if _IPV4_RE.match(address.host) or address.ipv6:
        return address
    try:
        socket.getaddrinfo(address.host, address.port, family=socket.AF_INET)
    except OSError:
        raise AddressError(f"--{address.kind} {address.host}:{address.port}: host {address.host!r} "
                           "does not resolve") from None
    return address
