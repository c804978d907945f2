"""``mavsurv rtl``, ``pause``, ``resume``, ``goto-item``, ``status`` and ``params get|set``: a vehicle's
controls, each with one result line and an exit code (0 done, 1 refused or no answer, 2 bad input).

Thin: the work is in :mod:`mavsurv.link.vehicle_commands`.
"""

from __future__ import annotations

from typing import Any

import click

from mavsurv.cli import main
from mavsurv.cli.common import echo_json
from mavsurv.cli.link_options import address, address_options, link_options, open_link


def _run(opts: dict[str, Any], action: Any) -> Any:
    addr = address(opts)
    with open_link(addr, opts, timeout_s=opts["timeout_s"], retries=opts["retries"], quiet=opts["quiet"]) as link:
        return addr, link, action(link)


@main.command("rtl")
@address_options
@link_options
def rtl_cmd(**opts: Any) -> None:
    """Return to launch now (MAV_CMD_NAV_RETURN_TO_LAUNCH)."""
    from mavsurv.link.vehicle_commands import rtl

    addr, link, _ = _run(opts, rtl)
    click.echo(f"returning to launch: {link.autopilot} at {addr} accepted MAV_CMD_NAV_RETURN_TO_LAUNCH")


@main.command("pause")
@address_options
@link_options
def pause_cmd(**opts: Any) -> None:
    """Hold position; the mission keeps its current item.

    PX4 AUTO.LOITER, ArduCopter LOITER.
    """
    from mavsurv.link.vehicle_commands import HOLD_MODE, pause

    addr, link, _ = _run(opts, pause)
    click.echo(f"paused: {link.autopilot} at {addr} is in {HOLD_MODE.get(link.autopilot, 'LOITER')}")


@main.command("resume")
@address_options
@link_options
def resume_cmd(**opts: Any) -> None:
    """Continue the mission from its current item.

    PX4 AUTO.MISSION, ArduCopter AUTO.
    """
    from mavsurv.link.vehicle_commands import MISSION_MODE, resume

    addr, link, _ = _run(opts, resume)
    click.echo(f"resumed: {link.autopilot} at {addr} is in {MISSION_MODE.get(link.autopilot, 'MISSION')}")


@main.command("goto-item")
@click.argument("seq", type=click.IntRange(0, 65535))
@address_options
@link_options
def goto_item_cmd(seq: int, **opts: Any) -> None:
    """Make mission item SEQ current.

    SEQ is in the vehicle's numbering: ArduPilot's first item after home is 1.
    Sends MAV_CMD_DO_SET_MISSION_CURRENT (MISSION_SET_CURRENT if the command is not
    supported) and waits for MISSION_CURRENT to name SEQ.
    """
    from mavsurv.link.vehicle_commands import goto_item

    addr, _link, got = _run(opts, lambda link: goto_item(link, seq))
    click.echo(f"current item {got} at {addr}")


@main.command("status")
@address_options
@link_options
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
def status_cmd(as_json: bool, **opts: Any) -> None:
    """Show the vehicle's mode, position, battery and GPS fix.

    Also whether it is armed and its current mission item.
    """
    from mavsurv.link.vehicle_commands import status

    addr, _link, st = _run(opts, status)
    if as_json:
        echo_json({"address": str(addr), **st.to_json()})
        return
    click.echo(f"{addr}:")
    for line in st.lines():
        click.echo(f"  {line}")


@main.group("params")
def params_group() -> None:
    """Read or set vehicle parameters (each read back).

    PARAM_REQUEST_READ / PARAM_SET.
    """


@params_group.command("get")
@click.argument("names", nargs=-1, required=True)
@address_options
@link_options
def params_get_cmd(names: tuple[str, ...], **opts: Any) -> None:
    """Print NAME = VALUE for each parameter NAME."""
    from mavsurv.link.vehicle_commands import get_param

    _addr, _link, values = _run(opts, lambda link: [(n, get_param(link, n)) for n in names])
    for name, value in values:
        click.echo(f"{name} = {value:g}")


def _assignment(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    try:
        if not sep:
            raise ValueError
        return name.strip(), float(value)
    except ValueError:
        raise click.BadParameter(f"{text!r} is not NAME=VALUE with a number", param_hint="NAME=VALUE") from None


@params_group.command("set")
@click.argument("assignments", nargs=-1, required=True, metavar="NAME=VALUE...")
@address_options
@link_options
def params_set_cmd(assignments: tuple[str, ...], **opts: Any) -> None:
    """Set each NAME=VALUE and check the value read back.

    The value the vehicle reports back must be the one set.
    """
    from mavsurv.link.vehicle_commands import set_param

    pairs = [_assignment(a) for a in assignments]  # all checked before anything is sent
    _addr, _link, values = _run(opts, lambda link: [(n, set_param(link, n, v)) for n, v in pairs])
    for name, value in values:
        click.echo(f"{name} = {value:g} (read back)")
