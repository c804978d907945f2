"""Helpers shared by CLI commands: progress bars on stderr, JSON output."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from typing import Any

import click


def echo_json(obj: Any) -> None:
    """Print one JSON object on stdout (NaN/inf not allowed)."""
    click.echo(json.dumps(obj, indent=2, allow_nan=False))


class Progress:
    """A progress bar on stderr, silent when ``quiet``; usable as a callback ``update(done, total)``."""

    def __init__(self, label: str, total: int, quiet: bool) -> None:
        self.quiet = quiet or not total
        self.total = total
        self._bar: Any = None
        self._done = 0
        if not self.quiet:
            self._bar = click.progressbar(length=total, label=label, file=sys.stderr)
            self._bar.__enter__()

    def __call__(self, done: int, total: int | None = None) -> None:
        """Show ``done`` of ``total`` (a new total resizes the bar)."""
        if self._bar is None:
            return
        if total is not None and total != self._bar.length:
            self._bar.length = total
        step = max(0, done - self._done)
        self._done = max(self._done, done)
        if step:
            self._bar.update(step)

    def close(self) -> None:
        """Finish the bar (idempotent)."""
        if self._bar is not None:
            self._bar.__exit__(None, None, None)
            self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


ProgressFn = Callable[[int, int], None]


class FiniteFloat(click.FloatRange):
    """A FloatRange that also refuses NaN and infinities (click lets them through)."""

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        """Parse as click's FloatRange does, then refuse NaN and infinities."""
        rv = super().convert(value, param, ctx)
        if not math.isfinite(rv):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return rv


def signing_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``--signing-key FILE`` / ``--signing-passphrase TEXT`` (MAVLink 2 signing) for any vehicle command.

    The command gets ``signing_key_file`` and ``signing_passphrase``; turn them into
    a key with :func:`signing_key_from`.  The passphrase may also come from the
    ``MAVSURV_SIGNING_PASSPHRASE`` environment variable (kept out of shell history).
    """
    fn = click.option("--signing-passphrase", "signing_passphrase", metavar="TEXT", default=None,
                      envvar="MAVSURV_SIGNING_PASSPHRASE", show_envvar=True,
                      help="Sign with SHA-256(TEXT) as the key, as MAVProxy's 'signing setup TEXT' does.")(fn)
    return click.option("--signing-key", "signing_key_file", metavar="FILE", default=None,
                        type=click.Path(dir_okay=False),
                        help="Sign MAVLink 2 frames with this 32-byte key file (mode 0600); refuse unsigned ones.")(fn)


def signing_key_from(signing_key_file: str | None, signing_passphrase: str | None) -> bytes | None:
    """The key of :func:`signing_options` (None: no signing); both at once is a usage error."""
    from mavsurv.errors import InputError
    from mavsurv.wire.signing import key_from_passphrase, read_key_file

    if signing_key_file is not None and signing_passphrase is not None:
        raise InputError("give --signing-key or --signing-passphrase, not both")
    if signing_key_file is not None:
        return read_key_file(signing_key_file)
    if signing_passphrase is not None:
        return key_from_passphrase(signing_passphrase)
    return None
