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


def echo_notes(mission: Any) -> None:
    """The builder's notes (e.g. capped acceptance radii) as ``mavsurv: note: ...`` lines on stderr."""
    for note in getattr(mission, "notes", ()):
        click.echo(f"mavsurv: note: {note}", err=True)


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
