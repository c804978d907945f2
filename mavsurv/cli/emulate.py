"""``mavsurv emulate``: run the bundled point-mass autopilot on a UDP port until Ctrl-C."""

from __future__ import annotations

import math
import signal
import threading
import time
from pathlib import Path
from typing import Any

import click

from mavsurv.cli import main
from mavsurv.cli.common import SEED, OutputFile, signing_key_from_context, signing_options
from mavsurv.cli.emulate_fleet import fleet_banner, fleet_options, fleet_settings, make_fleet
from mavsurv.cli.emulate_options import (
    check_exposure,
    describe_profile,
    exposure_warning,
    fault_modes,
    fault_options,
    is_loopback,
    link_profile,
    param_options,
    param_profile,
    radio_options,
)
from mavsurv.errors import InputError, LinkError

#: Signals that stop ``mavsurv emulate`` cleanly (the ``stopped`` line and a ``stop`` log event).
_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)

#: Where the emulator listens by default: PX4 SITL binds its API link here too.
DEFAULT_UDPIN = "127.0.0.1:14580"


def _home(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    if len(parts) != 3:
        raise InputError(f"--home {text!r}: expected LAT,LON,ALT (degrees, degrees, metres AMSL)")
    try:
        lat, lon, alt = (float(p) for p in parts)
    except ValueError:
        raise InputError(f"--home {text!r}: LAT,LON,ALT must be numbers") from None
    if not (math.isfinite(lat) and -90 <= lat <= 90):
        raise InputError(f"--home {text!r}: latitude {lat} outside -90..90")
    if not (math.isfinite(lon) and -180 <= lon <= 180):
        raise InputError(f"--home {text!r}: longitude {lon} outside -180..180")
    if not (math.isfinite(alt) and -500 <= alt <= 9000):
        raise InputError(f"--home {text!r}: altitude {alt} outside -500..9000 m")
    return lat, lon, alt


def _probability(name: str, p: float) -> float:
    if not (math.isfinite(p) and 0.0 <= p < 1.0):
        raise InputError(f"--{name} {p}: expected a probability in [0, 1)")
    return p


class _OneLineCommand(click.Command):
    """Option errors as one line (``mavsurv: error: ...``, exit 2) instead of click's usage block."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        try:
            return super().parse_args(ctx, args)
        except click.UsageError as exc:
            raise InputError(f"emulate: {exc.format_message()}") from None


@main.command(cls=_OneLineCommand)
@click.option(
    "--udpin",
    metavar="[HOST:]PORT",
    default=None,
    help=f"Listen here; clients connect with --udp HOST:PORT (pymavlink udpout:HOST:PORT). "
         f"[default: {DEFAULT_UDPIN}]",
)
@click.option(
    "--udp",
    metavar="HOST:PORT",
    default=None,
    help="Send to a ground station listening there (like SITL), and answer whoever talks back.",
)
@click.option(
    "--autopilot",
    type=click.Choice(["px4", "ardupilot"]),
    default="px4",
    show_default=True,
    help="Flavour: modes, parameters, ArduPilot's home at seq 0.",
)
@click.option("--speedup", type=float, default=1.0, show_default=True, help="Simulated seconds per real second.")
@click.option(
    "--home",
    "home_text",
    metavar="LAT,LON,ALT",
    default="47.397742,8.545594,488.0",
    show_default=True,
    help="Home position (degrees, degrees, metres AMSL).",
)
@click.option("--loss", type=float, default=0.0, show_default=True, help="Drop this share of datagrams (both ways).")
@click.option("--duplicate", type=float, default=0.0, show_default=True, help="Duplicate this share of datagrams.")
@click.option("--reorder", type=float, default=0.0, show_default=True, help="Reorder this share of datagrams.")
@click.option("--delay-s", type=float, default=0.0, show_default=True, help="Add this latency to every datagram.")
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of the fault injection.")
@click.option("--legacy-requests", is_flag=True, help="Request upload items with MISSION_REQUEST (as ArduPilot).")
@click.option("--capacity", type=int, default=1000, show_default=True, help="Most items per plan (NO_SPACE beyond).")
@click.option(
    "--busy-s",
    type=float,
    default=0.0,
    show_default=True,
    help="Answer uploads with NO_SPACE for this long after start (ArduPilot boot).",
)
@click.option(
    "--prearm-s",
    type=float,
    default=0.0,
    show_default=True,
    help="Refuse arming for this long after start (real seconds), as a booting autopilot does (PX4 ~35 s).",
)
@click.option(
    "--mission-settle-s",
    type=float,
    default=0.0,
    show_default=True,
    help="PX4: refuse to start a new mission for this long after its upload (real PX4: ~0.1 s).",
)
@click.option(
    "--log", "log_path", type=OutputFile(append=True), default=None, help="Append a JSON-lines event log here."
)
@click.option("--duration-s", type=float, default=None, help="Stop after this many real seconds (default: Ctrl-C).")
@click.option("--sysid", type=int, default=1, show_default=True,
              help="MAVLink system id (give several vehicles on one link distinct ones).")
@click.option("--serial", "serial_path", metavar="DEVICE", default=None,
              help="Also serve this serial device or pty end (e.g. one end of a socat pty pair).")
@fleet_options
@radio_options
@fault_options
@param_options
@signing_options
def emulate(
    udpin: str | None,
    udp: str | None,
    autopilot: str,
    speedup: float,
    home_text: str,
    loss: float,
    duplicate: float,
    reorder: float,
    delay_s: float,
    seed: int,
    legacy_requests: bool,
    capacity: int,
    busy_s: float,
    prearm_s: float,
    mission_settle_s: float,
    log_path: str | None,
    duration_s: float | None,
    sysid: int,
    serial_path: str | None,
    **kw: Any,
) -> None:
    """Run emulated PX4 or ArduPilot quadcopters.

    It is sysid 1 (unless --sysid), compid 1, and speaks MAVLink 2 over UDP (and with
    --serial over a serial line too) until Ctrl-C.  With --vehicles N: N vehicles,
    sysid 1..N, on one port (or a port each with --port-per-vehicle).
    """
    from mavsurv.emulator import Emulator
    from mavsurv.link.address import parse_address

    if udpin is not None and udp is not None:
        raise InputError("give --udpin or --udp, not both")
    if not (math.isfinite(speedup) and 0.1 <= speedup <= 10000):
        raise InputError(f"--speedup {speedup}: expected 0.1 .. 10000")
    if not (math.isfinite(delay_s) and 0 <= delay_s <= 10):
        raise InputError(f"--delay-s {delay_s}: expected 0 .. 10 seconds")
    for name, value in (("busy-s", busy_s), ("prearm-s", prearm_s), ("mission-settle-s", mission_settle_s)):
        if not (math.isfinite(value) and value >= 0):
            raise InputError(f"--{name} {value}: expected a duration >= 0")
    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
        raise InputError(f"--duration-s {duration_s}: expected a duration > 0")
    if not 1 <= sysid <= 255:
        raise InputError(f"--sysid {sysid}: expected 1 .. 255")
    if not 1 <= capacity < 65535:
        raise InputError(f"--capacity {capacity}: expected 1 .. 65534")
    fleet_opts = fleet_settings(kw, sysid=sysid, serial=serial_path is not None)
    home = _home(home_text)
    for name, p in (("loss", loss), ("duplicate", duplicate), ("reorder", reorder)):
        _probability(name, p)
    link = link_profile(kw, loss, duplicate, reorder, delay_s)
    faults = fault_modes(kw)
    profile = param_profile(kw)
    key = signing_key_from_context()
    bind_host = kw.pop("bind_host")
    allow_remote = kw.pop("allow_remote")
    remote: tuple[str, int] | None = None
    if udp is not None:
        addr = parse_address("udp", udp)
        remote = (addr.host, addr.port)
        # bind where the datagrams can go: this machine's loopback for a local peer, else every interface
        local = is_loopback(addr.host)
        host, port = (("::1" if local else "::") if addr.ipv6 else ("127.0.0.1" if local else "0.0.0.0")), 0
        why = f"--udp {udp.strip()}"
        there = f"[{addr.host}]:{addr.port}" if addr.ipv6 else f"{addr.host}:{addr.port}"
        how = f"sending to {there} (clients listen there: --udpin {there}, pymavlink udpin:{there})"
    else:
        text = (udpin if udpin is not None else DEFAULT_UDPIN).strip()
        ephemeral = text == "0" or text.endswith(":0")  # port 0: let the OS pick (printed below)
        addr = parse_address("udpin", text[:-1] + "1" if ephemeral else text)
        # A bare port binds loopback, not every interface: opening the vehicle to the
        # network must be asked for with an explicit host.
        host = "127.0.0.1" if ":" not in text or text.startswith(":") else addr.host
        port = 0 if ephemeral else addr.port
        how = ""
        why = f"--udpin {text}"
    if bind_host is not None:
        from mavsurv.link.address import _check_host

        _check_host(bind_host, "--bind")
        host = bind_host
        why = f"--bind {bind_host}"
    check_exposure(host, allow_remote, why)  # opening the vehicle to the network must be meant
    options: dict[str, Any] = dict(
        autopilot=autopilot,
        speedup=speedup,
        home=home,
        loss=loss,
        duplicate=duplicate,
        reorder=reorder,
        delay_s=delay_s,
        legacy_requests=legacy_requests,
        capacity=capacity,
        seed=seed,
        log_path=log_path,
        busy_s=busy_s,
        prearm_s=prearm_s,
        link=link,
        signing_key=key,
        mission_settle_s=mission_settle_s,
        profile=profile,
    )
    emu: Any
    if fleet_opts.is_fleet:
        emu = make_fleet(fleet_opts, faults, host=host, port=port, remote=remote, options=options)
    else:
        emu = Emulator(host=host, port=port, remote=remote, faults=faults, sysid=sysid,
                       battery=fleet_opts.battery(), **options)
    if log_path is not None and Path(log_path).is_dir():
        raise InputError(f"--log {log_path}: is a directory")
    # SIGINT (Ctrl-C) and SIGTERM stop the vehicle cleanly from the moment it starts:
    # the handlers are in place before the start-up line tells anyone to press Ctrl-C.
    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda _sig, _frame: stop.set()) for sig in _STOP_SIGNALS}
    try:
        try:
            emu.start()
        except OSError as exc:
            if exc.filename is not None:  # the log file
                raise InputError(f"--log {log_path}: {exc.strerror or exc}") from None
            raise LinkError(f"cannot bind {host}:{port}: {exc.strerror or exc}") from None
        bridge = None
        if serial_path is not None:
            from mavsurv.emulator.serial_bridge import SerialBridge

            try:
                bridge = SerialBridge.open(serial_path, ("::1" if ":" in host else "127.0.0.1", emu.port)).start()
            except OSError as exc:
                emu.stop()
                raise InputError(f"--serial {serial_path}: {exc.strerror or exc}") from None
            how = f"on serial {serial_path} (and UDP {emu.address})"
        try:
            if fleet_opts.is_fleet:
                how = fleet_banner(emu, autopilot, remote)
                click.echo(f"mavsurv emulate: {how}, {_pace(emu.effective_speedup, speedup)}; Ctrl-C stops", err=True)
            elif not how:
                # a form every command takes: --udp H:P (and check --vehicle H:P), or pymavlink's udpout:H:P
                here = emu.address.replace("0.0.0.0:", "127.0.0.1:").replace("[::]:", "[::1]:")  # from this machine
                how = f"listening on {emu.address} (connect with --udp {here}, pymavlink udpout:{here})"
            if not fleet_opts.is_fleet:
                pace = _pace(emu.effective_speedup, speedup)
                click.echo(f"mavsurv emulate: {autopilot} vehicle sysid {sysid} {how}, {pace}; Ctrl-C stops", err=True)
            whose = f" (sysid {fleet_opts.fault_sysid})" if fleet_opts.fault_sysid is not None else ""
            extras = [f"link: {link.describe()}" if not link.transparent else "",
                      f"faults{whose}: {faults.describe()}" if faults.any else "", describe_profile(profile),
                      fleet_opts.describe_battery(),
                      "MAVLink 2 signing on (unsigned frames refused)" if key is not None else ""]
            if any(extras):
                click.echo("mavsurv emulate: " + "; ".join(e for e in extras if e), err=True)
            warning = exposure_warning(host)
            if warning:
                click.echo(warning, err=True)
            deadline = math.inf if duration_s is None else time.monotonic() + duration_s
            while not stop.is_set() and time.monotonic() < deadline:
                stop.wait(min(0.2, max(0.0, deadline - time.monotonic())))
        finally:
            if bridge is not None:
                bridge.stop()
            emu.stop()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    sim_s = emu.sim_time_s() if fleet_opts.is_fleet else emu.nav.sim_time_s
    click.echo(f"mavsurv emulate: stopped after {sim_s:.1f} s simulated", err=True)


def _pace(eff: float, speedup: float) -> str:
    return f"speedup {eff:g}x" if eff == speedup else f"speedup {speedup:g}x limited to {eff:g}x"
