"""``mavsurv emulate`` options for radio link profiles, failing-vehicle modes, the airframe and its parameters,
and exposure.

Thin: the figures become a :class:`~mavsurv.emulator.radio.LinkProfile`, a
:class:`~mavsurv.emulator.fault_modes.FaultModes` and a :class:`~mavsurv.emulator.params.ParamProfile`;
bad values are one-line input errors.
"""

from __future__ import annotations

import ipaddress
import math
from collections.abc import Callable
from typing import Any

import click

from mavsurv.errors import InputError

_PRESETS = ("sik-57600", "lte", "wifi")


def radio_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """--link PRESET and the figures that override it."""
    opts = [
        click.option("--link", "link_preset", type=click.Choice(_PRESETS), default=None,
                     help="A radio link preset (figures in docs/reliability.md); the options below override it."),
        click.option("--latency-ms", type=float, default=None, help="One-way latency added to every datagram."),
        click.option("--jitter-ms", type=float, default=None, help="Extra latency, uniform in [0, J] (order kept)."),
        click.option("--bandwidth-bps", type=float, default=None,
                     help="Serialise datagrams at this many bits per second (0 = unlimited)."),
        click.option("--burst-loss", type=float, default=None,
                     help="Share of datagrams lost in bursts (Gilbert-Elliott), e.g. 0.1."),
        click.option("--burst-ms", type=float, default=None, help="Mean duration of a burst (fade) [default: 100]."),
    ]
    for opt in reversed(opts):
        fn = opt(fn)
    return fn


def fault_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Failing-vehicle modes (docs/reliability.md, 'Fault modes')."""
    opts = [
        click.option("--nack-at", type=int, default=None, metavar="K", help="Answer upload item K with a NACK."),
        click.option("--silent-from", type=int, default=None, metavar="K",
                     help="Mission service silent from the request for item K on."),
        click.option("--reboot-at", type=int, default=None, metavar="K",
                     help="Reboot when upload item K arrives (heartbeat gap, new boot time, empty mission)."),
        click.option("--lose-after-s", type=float, default=None, metavar="S",
                     help="Lose an accepted mission S real seconds after accepting it."),
        click.option("--answer-sysid", type=int, default=None, metavar="N",
                     help="Send mission replies from system id N (heartbeat stays 1)."),
        click.option("--rival-gcs", is_flag=True, help="Another ground station holds the upload: DENIED."),
        click.option("--bind", "bind_host", default=None, metavar="HOST",
                     help="Address to bind [default: 127.0.0.1]; beyond loopback needs --allow-remote."),
        click.option("--allow-remote", is_flag=True,
                     help="Allow binding beyond loopback (--bind/--udpin 0.0.0.0, --udp to another host): anyone "
                          "who reaches the port can command the vehicle."),
    ]
    for opt in reversed(opts):
        fn = opt(fn)
    return fn


def param_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """The airframe the vehicle claims and its parameter service (docs/emulator.md, 'Parameters')."""
    opts = [
        click.option("--vehicle-type", type=click.Choice(["multicopter", "fixed-wing"]), default="multicopter",
                     show_default=True, help="HEARTBEAT type (QUADROTOR or FIXED_WING) and its parameter names."),
        click.option("--params", "param_level", type=click.Choice(["full", "minimal", "none"]), default="full",
                     show_default=True,
                     help="Parameters the vehicle has: all, only radius and altitudes, or none (reads go unanswered)."),
        click.option("--param-delay-s", type=float, default=0.0, show_default=True, metavar="S",
                     help="Answer each PARAM_REQUEST_READ S real seconds late (0 .. 10)."),
    ]
    for opt in reversed(opts):
        fn = opt(fn)
    return fn


def param_profile(kw: dict[str, Any]) -> Any:
    """The ParamProfile of the options (popped from ``kw``)."""
    from mavsurv.emulator.params import ParamProfile

    vehicle, level, delay_s = kw.pop("vehicle_type"), kw.pop("param_level"), kw.pop("param_delay_s")
    if not (math.isfinite(delay_s) and 0 <= delay_s <= 10):
        raise InputError(f"--param-delay-s {delay_s}: expected 0 .. 10 seconds")
    return ParamProfile(vehicle=vehicle.replace("-", "_"), params=level, delay_s=delay_s)


def describe_profile(p: Any) -> str:
    """``fixed-wing airframe; parameters: none; parameter reads answered 1 s late`` (non-defaults only)."""
    parts = [f"{p.vehicle.replace('_', '-')} airframe" if p.vehicle != "multicopter" else "",
             f"parameters: {p.params}" if p.params != "full" else "",
             f"parameter reads answered {p.delay_s:g} s late" if p.delay_s else ""]
    return "; ".join(x for x in parts if x)


def link_profile(kw: dict[str, Any], loss: float, duplicate: float, reorder: float, delay_s: float) -> Any:
    """The LinkProfile of the options (popped from ``kw``)."""
    from mavsurv.emulator.radio import profile

    preset = kw.pop("link_preset")
    lat, jit, bw = kw.pop("latency_ms"), kw.pop("jitter_ms"), kw.pop("bandwidth_bps")
    burst, burst_ms = kw.pop("burst_loss"), kw.pop("burst_ms")
    if lat is not None and delay_s:
        raise InputError("give --latency-ms or --delay-s, not both")
    figures = {
        "latency_s": lat / 1000 if lat is not None else (delay_s or None),
        "jitter_s": jit / 1000 if jit is not None else None,
        "bandwidth_bps": bw, "burst_loss": burst,
        "burst_s": burst_ms / 1000 if burst_ms is not None else None,
        "loss": loss or None, "duplicate": duplicate or None, "reorder": reorder or None,
    }
    try:
        return profile(preset, **figures)
    except ValueError as exc:
        raise InputError(f"emulate: link figures: {exc}") from None


def fault_modes(kw: dict[str, Any]) -> Any:
    """The FaultModes of the options (popped from ``kw``)."""
    from mavsurv.emulator.fault_modes import FaultModes

    names = ("nack_at", "silent_from", "reboot_at", "lose_after_s", "answer_sysid", "rival_gcs")
    values = {n: kw.pop(n) for n in names}
    try:
        return FaultModes(**values)
    except ValueError as exc:
        raise InputError(f"emulate: fault mode: {exc}") from None


def is_loopback(host: str) -> bool:
    """Whether ``host`` is this machine only (127.0.0.0/8, ::1, localhost).

    >>> is_loopback("127.0.0.1"), is_loopback("::1"), is_loopback("0.0.0.0"), is_loopback("192.168.1.5")
    (True, True, False, False)
    """
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def check_exposure(host: str, allow_remote: bool, why: str) -> None:
    """Refuse to bind ``host`` beyond loopback unless ``--allow-remote`` was given.

    Args:
        host: the address the emulator would bind.
        allow_remote: ``--allow-remote`` given.
        why: the option that asked for it, for the message (``--bind 0.0.0.0``).

    Raises:
        InputError: ``host`` is not loopback and ``allow_remote`` is false.
    """
    if allow_remote or is_loopback(host):
        return
    raise InputError(f"emulate: {why} would bind {host}, beyond loopback, where anyone who can reach the port "
                     "can upload missions and command the vehicle; add --allow-remote to mean it "
                     "(and consider --signing-key)")


def exposure_warning(host: str) -> str | None:
    """A warning line when ``host`` is reachable beyond this machine (not loopback)."""
    if is_loopback(host):
        return None
    return (f"mavsurv emulate: warning: listening on {host}, beyond loopback: anyone who can reach this port "
            "can upload missions and command the vehicle (use --signing-key, or --bind 127.0.0.1)")


__all__ = ["check_exposure", "describe_profile", "exposure_warning", "fault_modes", "fault_options", "is_loopback",
           "link_profile", "param_options", "param_profile", "radio_options"]
