"""``mavsurv signing``: make a key file, install a key on a vehicle (SETUP_SIGNING)."""

from __future__ import annotations

import click

from mavsurv.cli import main
from mavsurv.cli.common import FiniteFloat, OutputFile, signing_key_from, signing_key_from_context, signing_options


@main.group("signing")
def signing_group() -> None:
    """MAVLink 2 signing keys: make one, install one."""


@signing_group.command("keygen")
@click.argument("key_file", type=OutputFile())
def keygen_cmd(key_file: str) -> None:
    """Write a new random signing key to KEY_FILE.

    32 bytes, mode 0600; an existing file is refused.
    KEY_FILE's folder must exist and be writable (checked first, as for every output file).
    """
    import os
    import secrets
    from pathlib import Path

    from mavsurv.errors import InputError
    from mavsurv.wire.signing import fingerprint, write_key_file

    if os.path.lexists(key_file):
        raise InputError(f"{key_file}: exists; not overwriting a key")
    key = secrets.token_bytes(32)
    write_key_file(key_file, key)  # O_EXCL, mode 0600 from creation; removed again if the write fails
    Path(key_file).chmod(0o600)  # the umask may have taken bits away, never added any
    click.echo(f"wrote a new signing key to {key_file} (mode 0600, key id {fingerprint(key)})")


@signing_group.command("setup")
@click.option("--udp", metavar="HOST:PORT", help="Send to a vehicle that listens (mavsurv emulate).")
@click.option("--udpin", metavar="[HOST:]PORT", help="Listen for a vehicle that sends to us.")
@click.option("--tcp", metavar="HOST:PORT", help="Connect to a TCP server.")
@click.option("--new-key", "new_key_file", type=click.Path(dir_okay=False), default=None,
              help="Install this key file (0600).")
@click.option("--new-passphrase", default=None, envvar="MAVSURV_NEW_SIGNING_PASSPHRASE",
              help="Install SHA-256 of this passphrase.")
@click.option("--disable", is_flag=True, help="Ask the vehicle to stop signing (an all-zero key).")
@click.option("--timeout-s", default=10.0, show_default=True, type=FiniteFloat(0.1, 3600),
              help="Wait this long for the vehicle's HEARTBEAT, and for its answer.")
@signing_options
def setup_cmd(udp: str | None, udpin: str | None, tcp: str | None, new_key_file: str | None,
              new_passphrase: str | None, disable: bool, timeout_s: float) -> None:
    """Install a signing key on a vehicle (SETUP_SIGNING).

    Talk with --signing-key if the vehicle signs already.
    The key crosses the link in clear unless the link is already signed: do this over
    a cable or loopback.  Success is a HEARTBEAT signed with the new key.
    """
    from mavsurv.cli.link_options import refused_give_up_s, say
    from mavsurv.errors import InputError
    from mavsurv.link.address import from_options
    from mavsurv.link.signing import setup_signing
    from mavsurv.link.vehicle_link import VehicleLink

    given = sum(x is not None for x in (new_key_file, new_passphrase)) + int(disable)
    if given != 1:
        raise InputError("give exactly one of --new-key, --new-passphrase, --disable")
    new = bytes(32) if disable else signing_key_from(new_key_file, new_passphrase)
    assert new is not None
    current = signing_key_from_context()
    addr = from_options(udp, udpin, tcp)
    with VehicleLink.connect(addr, timeout_s=timeout_s, signing_key=current, status=say(False),
                             refused_give_up_s=refused_give_up_s()) as link:
        key_id = setup_signing(link, new, timeout_s=timeout_s)
    what = "signing disabled" if key_id == "off" else f"signing key {key_id} installed"
    click.echo(f"{what} on the vehicle at {addr}")
