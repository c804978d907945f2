"""Address parsing: the three CLI forms, their pymavlink URLs, and every malformed shape."""

from __future__ import annotations

import pytest

from mavsurv.errors import AddressError
from mavsurv.link.address import Address, from_options, parse_address, parse_url


@pytest.mark.parametrize(
    ("kind", "text", "url"),
    [
        ("udp", "127.0.0.1:14540", "udpout:127.0.0.1:14540"),
        ("udp", "localhost:14540", "udpout:localhost:14540"),
        ("udpin", "14550", "udpin:0.0.0.0:14550"),
        ("udpin", ":14550", "udpin:0.0.0.0:14550"),
        ("udpin", "127.0.0.1:14550", "udpin:127.0.0.1:14550"),
        ("tcp", "sitl-host.example:5760", "tcp:sitl-host.example:5760"),
        ("tcp", " 10.0.0.2:5760 ", "tcp:10.0.0.2:5760"),
    ],
)
def test_good_addresses_map_to_pymavlink_urls(kind: str, text: str, url: str) -> None:
    addr = parse_address(kind, text)
    assert addr.url == url
    assert parse_url(addr.url) == addr


@pytest.mark.parametrize(
    ("kind", "text", "needle"),
    [
        ("udp", "", "empty"),
        ("udp", "14540", "HOST:PORT"),
        ("udp", ":14540", "missing host"),
        ("udp", "127.0.0.1:", "not a number"),
        ("udp", "127.0.0.1:abc", "not a number"),
        ("udp", "127.0.0.1:0", "outside 1..65535"),
        ("udp", "127.0.0.1:70000", "outside 1..65535"),
        ("tcp", "300.1.1.1:5760", "not a valid IPv4"),
        ("tcp", "bad host:5760", "not a valid host"),
        ("tcp", "-x:5760", "not a valid host"),
        ("udpin", "12.5", "not a number"),
        ("radio", "x:1", "not understood"),
        ("serial", "x:1", "1 baud is not a standard rate"),
        ("serial", ":57600", "missing device"),
        ("udp", "[::1]14550", r"expected \[IPV6\]:PORT"),
    ],
)
def test_malformed_addresses_raise_address_error(kind: str, text: str, needle: str) -> None:
    with pytest.raises(AddressError, match=needle) as info:
        parse_address(kind, text)
    assert info.value.exit_code == 2


def test_exactly_one_option_is_required() -> None:
    assert from_options(None, None, "127.0.0.1:5760") == Address(kind="tcp", host="127.0.0.1", port=5760)
    with pytest.raises(AddressError, match="no vehicle address"):
        from_options(None, None, None)
    with pytest.raises(AddressError, match="only one"):
        from_options("127.0.0.1:1", "2", None)


def test_str_names_kind_and_endpoint() -> None:
    assert str(parse_address("udp", "127.0.0.1:14540")) == "udp 127.0.0.1:14540"
    with pytest.raises(AddressError):
        parse_url("serial:/dev/ttyUSB0")


def test_unresolvable_host_is_an_address_error() -> None:
    from mavsurv.errors import AddressError
    from mavsurv.link.address import from_options

    with pytest.raises(AddressError, match="does not resolve"):
        from_options("nosuchhost.invalid:14550", None, None)
    assert from_options("localhost:14550", None, None).host == "localhost"
