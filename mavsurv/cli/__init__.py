"""The ``mavsurv`` command line: a click group whose commands live one topic per module.

Errors: every :class:`~mavsurv.errors.MavsurvError` becomes one line on stderr
(``mavsurv: error: ...``) with its exit code (2 input, 1 run time); no traceback.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from typing import Any

import click

from mavsurv.errors import MavsurvError

_STATE = {"interrupted": False}


class _Terminated(KeyboardInterrupt):
    """SIGTERM, turned into an exception so that ``finally`` blocks and atomic writes clean up."""


def _raise_terminated(_sig: int, _frame: object) -> None:
    raise _Terminated


def _ignore_stop_signals() -> None:
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)


class _Group(click.Group):
    """A group that turns library errors into one clean line and an exit code.

    Click's own usage errors (a bad option value, a missing option) are shown the
    same way: one line naming the problem, exit 2, instead of click's three-line
    usage block.
    """

    def main(self, *args: Any, standalone_mode: bool = True, **kwargs: Any) -> Any:
        run: Any = super().main  # click's overloads cannot be matched through *args
        if not standalone_mode:
            return run(*args, standalone_mode=False, **kwargs)
        previous = None
        if threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
            # SIGTERM ends a command as Ctrl-C does (exit 143): temporary files are removed.
            previous = signal.signal(signal.SIGTERM, _raise_terminated)
        try:
            rv = run(*args, standalone_mode=False, **kwargs)
        except click.ClickException as exc:
            click.echo(f"mavsurv: error: {exc.format_message()}", err=True)
            sys.exit(exc.exit_code)
        except click.Abort:
            click.echo("mavsurv: aborted", err=True)
            sys.exit(1)
        except MavsurvError as exc:  # raised while parsing the group's own options
            click.echo(f"mavsurv: error: {exc}", err=True)
            sys.exit(exc.exit_code)
        finally:
            # Put SIGTERM back for an in-process caller (tests); after an interruption the
            # stop signals stay ignored while the process exits (no traceback on a second one).
            if previous is not None and signal.getsignal(signal.SIGTERM) is _raise_terminated:
                signal.signal(signal.SIGTERM, previous)
        sys.exit(rv if isinstance(rv, int) else 0)

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        """Bare ``mavsurv`` prints the help and exits 0 (click's default is a usage error, exit 2)."""
        if not args and not ctx.resilient_parsing:
            click.echo(ctx.get_help())
            ctx.exit(0)
        return super().parse_args(ctx, args)

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except MavsurvError as exc:
            click.echo(f"mavsurv: error: {exc}", err=True)
            ctx.exit(exc.exit_code)
        except KeyboardInterrupt as exc:
            # A second Ctrl-C (or SIGTERM) while the workers wind down must not print a traceback.
            _ignore_stop_signals()
            _STATE["interrupted"] = True
            terminated = isinstance(exc, _Terminated)
            click.echo(f"mavsurv: {'terminated' if terminated else 'interrupted'}", err=True)
            ctx.exit(143 if terminated else 130)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="mavsurv")
def main() -> None:
    """Plan surveillance patrols with RL, export and upload them as MAVLink missions."""


def _register() -> None:
    # Each topic module defines its commands on `main`; import for the side effect.
    import importlib

    for mod in ("plan", "files", "emulate", "vehicle", "check", "control", "sweep", "signing", "view", "watch", "site"):
        try:
            importlib.import_module(f"mavsurv.cli.{mod}")
        except ModuleNotFoundError as exc:  # a topic not written yet
            if exc.name != f"mavsurv.cli.{mod}":
                raise


_register()


def run() -> None:
    """The console entry point (``mavsurv``, ``python -m mavsurv``): :data:`main`, leaving fast when interrupted.

    After a Ctrl-C the command has already unwound (``finally`` blocks ran, temporary
    files are gone, the one line is printed); what is left is interpreter shutdown,
    which waits for worker threads and tears numba, LLVM and SciPy down: 0.5 to 1.5 s
    on a loaded 2-core machine.  So an interrupted run flushes its output and ends
    with ``os._exit``.  Tests calling :data:`main` in process never take this path.
    """
    try:
        main(prog_name="mavsurv")
    except SystemExit as exc:
        if _STATE["interrupted"]:
            for stream in (sys.stdout, sys.stderr):
                with contextlib.suppress(Exception):
                    stream.flush()
            os._exit(exc.code if isinstance(exc.code, int) else 130)
        raise


if __name__ == "__main__":  # pragma: no cover
    run()
