"""``mavsurv emulate`` options for a fleet (``--vehicles N``, ``--port-per-vehicle``) and a battery.

Thin: the figures become a :class:`~mavsurv.emulator.battery.BatterySpec` and an
:class:`~mavsurv.emulator.fleet.EmulatedFleet`; bad values are one-line input errors.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import click

from mavsurv.errors import InputError

MAX_VEHICLES = 250  # mavsurv.emulator.fleet.MAX_VEHICLES (not imported: the CLI loads the emulator lazily)


@dataclass(frozen=True, slots=True)
class FleetOptions:
    """The fleet and battery options, checked."""

    vehicles: int
    port_per_vehicle: bool
    endurance_s: float | None
    swap_s: float
    battery_action: str
    fault_sysid: int | None

    @property
    def is_fleet(self) -> bool:
        """More than one vehicle, or a port each (then served by a fleet)."""
        return self.vehicles > 1 or self.port_per_vehicle

    def battery(self) -> Any:
        """The BatterySpec, or None without ``--endurance-s``."""
        from mavsurv.emulator.battery import BatterySpec

        if self.endurance_s is None:
            return None
        return BatterySpec(endurance_s=self.endurance_s, swap_s=self.swap_s, action=self.battery_action)

    def describe_battery(self) -> str:
        """``battery: 1200 s endurance, swapped after 180 s landed and disarmed, failsafe rtl`` (or "")."""
        if self.endurance_s is None:
            return ""
        swap = f", swapped after {self.swap_s:g} s landed and disarmed" if self.swap_s else ""
        return f"battery: {self.endurance_s:g} s endurance{swap}, failsafe {self.battery_action}"


def fleet_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """--vehicles, --port-per-vehicle, the battery and --fault-sysid (docs/emulator.md, 'A fleet')."""
    opts = [
        click.option("--vehicles", type=int, default=1, show_default=True, metavar="N",
                     help="Serve N vehicles, system ids 1..N, on one UDP port (like a mesh telemetry radio)."),
        click.option("--port-per-vehicle", is_flag=True,
                     help="Give vehicle i+1 port P+i (P = the --udpin port), like SITL instances."),
        click.option("--endurance-s", type=float, default=None, metavar="S",
                     help="Model a battery per vehicle that lasts S seconds of flight [default: none modelled]."),
        click.option("--swap-s", type=float, default=0.0, show_default=True, metavar="S",
                     help="Landed and disarmed S seconds, a vehicle's battery is full again (0 = never)."),
        click.option("--battery-failsafe", type=click.Choice(["rtl", "land", "warn"]), default="rtl",
                     show_default=True,
                     help="At the critical level: return (then land at emergency, PX4 COM_LOW_BAT_ACT=3), land, or "
                          "only warn."),
        click.option("--fault-sysid", type=int, default=None, metavar="K",
                     help="Give the fault modes (--nack-at ...) to vehicle K only [default: every vehicle]."),
    ]
    for opt in reversed(opts):
        fn = opt(fn)
    return fn


def fleet_settings(kw: dict[str, Any], *, sysid: int, serial: bool) -> FleetOptions:
    """The checked fleet options (popped from ``kw``).

    Raises:
        InputError: a value out of range, or options that do not go together.
    """
    o = FleetOptions(kw.pop("vehicles"), kw.pop("port_per_vehicle"), kw.pop("endurance_s"), kw.pop("swap_s"),
                     kw.pop("battery_failsafe"), kw.pop("fault_sysid"))
    if not 1 <= o.vehicles <= MAX_VEHICLES:
        raise InputError(f"--vehicles {o.vehicles}: expected 1 .. {MAX_VEHICLES}")
    if o.endurance_s is not None and not (math.isfinite(o.endurance_s) and o.endurance_s > 0):
        raise InputError(f"--endurance-s {o.endurance_s}: expected a duration > 0")
    if not (math.isfinite(o.swap_s) and o.swap_s >= 0):
        raise InputError(f"--swap-s {o.swap_s}: expected a duration >= 0")
    if o.swap_s and o.endurance_s is None:
        raise InputError("--swap-s needs --endurance-s (a battery to swap)")
    if o.is_fleet and sysid != 1:
        raise InputError(f"--sysid {sysid}: a fleet's vehicles are sysid 1..{o.vehicles}; give --vehicles or --sysid")
    if o.is_fleet and serial:
        raise InputError("--serial serves one vehicle; it does not go with --vehicles/--port-per-vehicle")
    last = o.vehicles if o.is_fleet else sysid
    if o.fault_sysid is not None and not (o.fault_sysid == last if not o.is_fleet else 1 <= o.fault_sysid <= last):
        raise InputError(f"--fault-sysid {o.fault_sysid}: no such vehicle (sysid {'1 .. ' if o.is_fleet else ''}"
                         f"{last})")
    return o


def make_fleet(o: FleetOptions, faults: Any, *, host: str, port: int, remote: tuple[str, int] | None,
               options: dict[str, Any]) -> Any:
    """The EmulatedFleet of the options (not started).

    Raises:
        InputError: the fleet refuses an option (a reboot fault, ports beyond 65535).
    """
    from mavsurv.emulator.fleet import EmulatedFleet

    ids = range(1, o.vehicles + 1) if o.fault_sysid is None else (o.fault_sysid,)
    per_sysid = dict.fromkeys(ids, faults) if faults.any else {}
    try:
        return EmulatedFleet(o.vehicles, port_per_vehicle=o.port_per_vehicle, host=host, port=port, remote=remote,
                             endurance_s=o.endurance_s, swap_s=o.swap_s, battery_action=o.battery_action,
                             faults=per_sysid, **options)
    except ValueError as exc:
        raise InputError(f"emulate: {exc}") from None


def fleet_banner(fleet: Any, autopilot: str, remote: tuple[str, int] | None) -> str:
    """Where the fleet's vehicles are, in the project's address syntax (``--udp H:P``, pymavlink ``udpout:H:P``)."""
    n = len(fleet.vehicles)
    head = f"{n} {autopilot} vehicles sysid 1..{n}"
    if remote is not None:
        targets = [v.remote for v in fleet.vehicles]
        there = [f"[{h}]:{p}" if ":" in h else f"{h}:{p}" for h, p in targets]
        if not fleet.port_per_vehicle:
            return (f"{head} on one port (a mesh radio) sending to {there[0]} "
                    f"(clients listen there: --udpin {there[0]}, pymavlink udpin:{there[0]})")
        each = ", ".join(f"sysid {v.sysid} to {t}" for v, t in zip(fleet.vehicles, there, strict=True))
        return f"{head}, a port each (like SITL instances) sending: {each} (clients listen there: --udpin HOST:PORT)"
    here = [_local(a) for a in fleet.addresses]
    if not fleet.port_per_vehicle:
        return (f"{head} on one port (a mesh radio) listening on {fleet.addresses[0]} "
                f"(connect with --udp {here[0]}, pymavlink udpout:{here[0]})")
    each = ", ".join(f"sysid {v.sysid} on {a}" for v, a in zip(fleet.vehicles, here, strict=True))
    return (f"{head}, a port each (like SITL instances): {each} "
            "(connect with --udp HOST:PORT, pymavlink udpout:HOST:PORT)")


def _local(address: str) -> str:
    """The address as this machine reaches it (a wildcard bind becomes loopback)."""
    return address.replace("0.0.0.0:", "127.0.0.1:").replace("[::]:", "[::1]:")


__all__ = ["FleetOptions", "fleet_banner", "fleet_options", "fleet_settings", "make_fleet"]
