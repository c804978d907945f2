"""The vehicle-address and link options shared by every command that talks to a vehicle, and opening the link.

``--udp``/``--udpin``/``--tcp``/``--serial`` (one of them), ``--target-sysid``/``--target-compid``
(pick one vehicle when several are heard), ``--timeout-s``, ``--retries``, ``-q``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, overload

import click
from click.core import ParameterSource

from mavsurv.cli.common import FiniteFloat, signing_key_from_context, signing_options

#: Without --target-sysid, listen this long after the first vehicle HEARTBEAT for others
#: (vehicles send one a second), so that a second vehicle on the link is noticed.
DISCOVER_S = 1.2
_Fn = Callable[..., Any]


@overload
def address_options(fn: _Fn, *, udp_multiple: bool = ...) -> _Fn: ...
@overload
def address_options(fn: None = None, *, udp_multiple: bool = ...) -> Callable[[_Fn], _Fn]: ...
def address_options(fn: _Fn | None = None, *, udp_multiple: bool = False) -> Any:
    """``--udp``, ``--udpin``, ``--tcp``, ``--serial``, ``--target-sysid``, ``--target-compid``.

    ``udp_multiple``: ``--udp`` may be repeated (``upload --fleet``: one address per vehicle); the
    command then gets a tuple and checks that it has one address otherwise (:func:`one_udp`).
    ``@address_options`` or ``@address_options(udp_multiple=True)``.
    """
    if fn is None:
        return lambda f: address_options(f, udp_multiple=udp_multiple)
    fn = click.option("--target-compid", type=click.IntRange(1, 255), default=None,
                      help="With --target-sysid: the vehicle component to talk to (default: its autopilot).")(fn)
    fn = click.option("--target-sysid", type=click.IntRange(1, 255), default=None,
                      help="Talk to the vehicle with this MAVLink system id (needed when several are heard).")(fn)
    fn = click.option("--serial", metavar="DEVICE[:BAUD]",
                      help="A serial port: telemetry radio or USB (e.g. /dev/ttyUSB0:57600; default 57600 baud).")(fn)
    fn = click.option("--tcp", metavar="HOST:PORT",
                      help="Connect to a TCP server (ArduPilot SITL: 127.0.0.1:5760).")(fn)
    fn = click.option("--udpin", metavar="[HOST:]PORT",
                      help="Listen for a vehicle that sends to us (PX4 SITL: 127.0.0.1:14540, works every time; "
                           "sim_vehicle.py: 14550).")(fn)
    more = (" With --fleet: once for all vehicles (a mesh radio), or once per vehicle in sysid order."
            if udp_multiple else "")
    return click.option("--udp", metavar="HOST:PORT", multiple=udp_multiple,
                        help="Send to a vehicle that listens (mavsurv emulate; PX4 SITL's 127.0.0.1:14580 only "
                             "for the first client after boot; IPv6 as [::1]:14550)." + more)(fn)


def one_udp(udp: tuple[str, ...] | str | None) -> str | None:
    """The one ``--udp`` of a command whose ``--udp`` may be repeated only with ``--fleet``."""
    if udp is None or isinstance(udp, str):
        return udp
    if len(udp) > 1:
        raise click.UsageError("--udp is given once (several only with --fleet: one per vehicle)")
    return udp[0] if udp else None


#: ``--timeout-s`` of every vehicle command but upload: the wait for the vehicle's first HEARTBEAT.
TIMEOUT_HELP = ("Wait this long for the vehicle's first HEARTBEAT (with this default, a --udp port where "
                "nothing listens fails after 5 s).")
#: ``--timeout-s`` of upload, where it also bounds the retries of a vehicle not ready to store a mission.
UPLOAD_TIMEOUT_HELP = (TIMEOUT_HELP[:-1] + "; also retry MAV_MISSION_NO_SPACE (storage not ready after boot) "
                       "for up to 10 s of it. Arming waits --ready-timeout-s.")



@overload
def link_options(fn: _Fn, *, timeout_help: str = ...) -> _Fn: ...
@overload
def link_options(fn: None = None, *, timeout_help: str = ...) -> Callable[[_Fn], _Fn]: ...
def link_options(fn: _Fn | None = None, *, timeout_help: str = TIMEOUT_HELP) -> Any:
    """``-q``, ``--retries``, ``--timeout-s``, and the signing options (read by :func:`open_link`).

    ``@link_options`` or ``@link_options(timeout_help=...)`` (what ``--timeout-s`` bounds in that command).
    """
    def add(f: Callable[..., Any]) -> Callable[..., Any]:
        f = signing_options(f)
        f = click.option("-q", "--quiet", is_flag=True, help="No progress bar or waiting message.")(f)
        f = click.option("--retries", default=5, show_default=True, type=click.IntRange(0, 100),
                         help="Re-sends of one protocol message before giving up.")(f)
        return click.option("--timeout-s", default=15.0, show_default=True, type=FiniteFloat(0.1, 3600),
                            help=timeout_help)(f)

    return add(fn) if fn is not None else add


def link_params(timeout_s: float, retries: int) -> Any:
    """LinkParams for the CLI's ``--timeout-s``/``--retries``."""
    from mavsurv.link.records import LinkParams

    return LinkParams(retries=retries, ready_timeout_s=min(timeout_s, 10.0))


def address(opts: dict[str, Any]) -> Any:
    """The one Address given by the options (AddressError otherwise)."""
    from mavsurv.link.address import from_options

    return from_options(opts.get("udp"), opts.get("udpin"), opts.get("tcp"), opts.get("serial"))


def say(quiet: bool) -> Callable[[str], None] | None:
    """A status printer on stderr (``mavsurv: ...``), or None when quiet."""
    return None if quiet else (lambda m: click.echo(f"mavsurv: {m}", err=True))


def refused_give_up_s() -> float | None:
    """How soon to give up on a ``--udp`` port whose host answers "port unreachable".

    With the default ``--timeout-s``: :data:`~mavsurv.link.discovery.REFUSED_GIVE_UP_S`
    (a wrong port fails in seconds, not after the whole timeout); an explicit
    ``--timeout-s`` is waited in full (e.g. for a vehicle that is still booting).
    """
    from mavsurv.link.discovery import REFUSED_GIVE_UP_S

    ctx = click.get_current_context(silent=True)
    if ctx is None or "timeout_s" not in ctx.params:
        return None
    return REFUSED_GIVE_UP_S if ctx.get_parameter_source("timeout_s") == ParameterSource.DEFAULT else None


def open_link(addr: Any, opts: dict[str, Any], *, timeout_s: float, retries: int, quiet: bool,
              defer_discovery: bool = False) -> Any:
    """Connect a VehicleLink to ``addr`` with the target and link options, saying that it waits.

    ``defer_discovery``: the pre-flight reads run inside the discovery window (see
    :meth:`~mavsurv.link.vehicle_link.VehicleLink.connect`), which closes before anything changes.
    """
    from mavsurv.link.vehicle_link import VehicleLink

    return VehicleLink.connect(
        addr, timeout_s=timeout_s, params=link_params(timeout_s, retries), signing_key=signing_key_from_context(),
        target_sysid=opts.get("target_sysid"), target_compid=opts.get("target_compid"),
        discover_s=0.0 if opts.get("target_sysid") is not None else DISCOVER_S, status=say(quiet),
        refused_give_up_s=refused_give_up_s(),
        defer_discovery=defer_discovery,
    )
