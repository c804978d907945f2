"""The ``mavsurv`` command line: a click group whose commands live one topic per module.

Errors: every :class:`~mavsurv.errors.MavsurvError` becomes one line on stderr
(``mavsurv: error: ...``) with its exit code (2 input, 1 run time); no traceback.
"""

from __future__ import annotations

import sys
from typing import Any

import click

from mavsurv.errors import MavsurvError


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
        try:
            rv = run(*args, standalone_mode=False, **kwargs)
        except click.ClickException as exc:
            click.echo(f"mavsurv: error: {exc.format_message()}", err=True)
            sys.exit(exc.exit_code)
        except click.Abort:
            click.echo("mavsurv: aborted", err=True)
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) else 0)

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except MavsurvError as exc:
            click.echo(f"mavsurv: error: {exc}", err=True)
            ctx.exit(exc.exit_code)
        except KeyboardInterrupt:
            click.echo("mavsurv: interrupted", err=True)
            ctx.exit(130)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="mavsurv")
def main() -> None:
    """Plan surveillance patrols with RL, export and upload them as MAVLink missions."""


def _register() -> None:
    # Each topic module defines its commands on `main`; import for the side effect.
    import importlib

    for mod in ("plan", "files", "emulate", "vehicle", "signing"):
        try:
            importlib.import_module(f"mavsurv.cli.{mod}")
        except ModuleNotFoundError as exc:  # a topic not written yet
            if exc.name != f"mavsurv.cli.{mod}":
                raise


_register()

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
