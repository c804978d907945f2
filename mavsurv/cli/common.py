"""Helpers shared by CLI commands: progress bars and live status lines on stderr, JSON output, output-path checks."""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import click

from mavsurv.errors import InputError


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
            self._bar.length = self.total = total  # ``bar(bar.total)`` then fills the resized bar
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


class LiveLine:
    """A status line on stderr that follows long work (``fly``): redrawn in place on a terminal.

    Like :class:`Progress` it draws only on a terminal (on a pipe click's bar prints just its
    label; this prints nothing, so logs and the docs' examples stay as they are) and is silent
    when ``quiet``.  ``lines=True`` (``--progress``) also reports on a pipe: one plain line each
    time ``key`` changes, at most one per ``every_s``.  On a terminal it redraws at most every
    ``every_s`` and :meth:`close` erases the line, so the next message starts on a clean line.
    """

    def __init__(self, quiet: bool, *, lines: bool = False, every_s: float = 0.5, stream: Any = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.on = not quiet and (self.tty or lines)
        self.every_s = every_s
        self._last_s = -math.inf
        self._key: Any = object()
        self._width = 0

    def __call__(self, text: str, key: Any = None) -> None:
        """Show ``text`` (on a pipe only when ``key`` differs from the last one shown)."""
        if not self.on:
            return
        now = time.monotonic()
        if now - self._last_s < self.every_s or (not self.tty and key == self._key):
            return
        self._last_s, self._key = now, key
        if self.tty:
            self.stream.write("\r" + text.ljust(self._width))
            self._width = max(self._width, len(text))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        """Erase the line on a terminal (idempotent)."""
        if self.tty and self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
            self._width = 0

    def __enter__(self) -> LiveLine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def flight_progress(live: LiveLine, mission: Any) -> Callable[[int, float], None] | None:
    """``fly``'s progress callback: ``mavsurv: flying item 7 of 23 (NAV_WAYPOINT), sim 42.0 s`` on ``live``."""
    if not live.on:
        return None
    from mavsurv.mission.formats._common import command_name

    items = mission.items

    def show(seq: int, sim_s: float) -> None:
        what = f"item {seq} of {len(items)} ({command_name(items[seq].command)})" if 0 <= seq < len(items) \
            else "starting"
        live(f"mavsurv: flying {what}, sim {sim_s:.1f} s", key=seq)

    return show


class FiniteFloat(click.FloatRange):
    """A FloatRange that also refuses NaN and infinities (click lets them through).

    Without bounds the help shows ``FLOAT`` and no range (click's own text would be ``[x<=None]``).
    """

    def __init__(self, min: float | None = None, max: float | None = None,  # click's names
                 min_open: bool = False, max_open: bool = False, clamp: bool = False) -> None:
        super().__init__(min, max, min_open, max_open, clamp)
        if min is None and max is None:
            self.name = "float"

    def _describe_range(self) -> str:
        """Click's ``x>0``, ``0<=x<=3600``; empty (no bracket in the help) when unbounded."""
        if self.min is None and self.max is None:
            return ""
        return str(super()._describe_range())

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        """Parse as click's FloatRange does, then refuse NaN and infinities."""
        rv = super().convert(value, param, ctx)
        if not math.isfinite(rv):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return rv


# -- output paths: checked when the options are parsed, before any work starts ------------------
#: Rules (docs/bad-input.md): an output *file* needs an existing, writable parent directory
#: (as shell redirection and ``cp`` do); an output *directory* (``--out``) is created with its
#: parents (as ``mkdir -p``), so its nearest existing ancestor must be a writable directory.
#: Being root does not make ``/proc`` or a read-only mount writable, so each check tries to
#: create (and removes) a temporary file instead of trusting ``os.access``.


def _opt_name(param: click.Parameter | None) -> str:
    if param is None:
        return "path"
    if isinstance(param, click.Argument):
        return param.human_readable_name  # KEY_FILE, as the usage line names it
    opts = getattr(param, "opts", None) or [param.name or "path"]
    return "/".join(opts)


def _probe(directory: Path) -> str | None:
    """None if a file can be created in ``directory``, else why not."""
    try:
        fd, name = tempfile.mkstemp(prefix=".mavsurv-probe-", dir=directory)
    except OSError as exc:
        return exc.strerror or str(exc)
    os.close(fd)
    os.unlink(name)
    return None


def _nearest_existing(path: Path) -> Path:
    for cand in (path, *path.parents):
        if os.path.lexists(cand):
            return cand
    return Path(".")


def check_output_dir(path: str | os.PathLike[str], option: str = "--out") -> Path:
    """Refuse an output directory that exists as a file or cannot be created or written.

    Raises:
        InputError: one line naming the option, the path and the problem.
    """
    p = Path(path)
    where = f"{option} {os.fspath(path)}"
    if p.exists():
        if not p.is_dir():
            raise InputError(f"{where}: exists and is not a directory")
        why = _probe(p)
        if why:
            raise InputError(f"{where}: cannot write in it ({why})")
        return p
    anc = _nearest_existing(p.parent if str(p.parent) else Path("."))
    if not anc.is_dir():
        raise InputError(f"{where}: {anc} is not a directory")
    why = _probe(anc)
    if why:
        raise InputError(f"{where}: cannot create it in {anc} ({why})")
    return p


def check_output_file(
    path: str | os.PathLike[str], option: str = "-o", suffixes: Sequence[str] | None = None, *, append: bool = False
) -> Path:
    """Refuse an output file with an unknown suffix, a directory's name, or an unwritable place.

    Args:
        path: the file to be written (atomically, or appended to with ``append``).
        option: the option's name, for the message.
        suffixes: the suffixes allowed (lower case, with the dot); None allows any.
        append: the file is appended to in place (a log), so it must itself be writable.

    Raises:
        InputError: one line naming the option, the path and the problem.
    """
    p = Path(path)
    where = f"{option} {os.fspath(path)}"
    if suffixes is not None and p.suffix.lower() not in suffixes:
        got = f"suffix {p.suffix!r}" if p.suffix else "no suffix"
        raise InputError(f"{where}: {got}, expected {' or '.join(suffixes)}")
    if p.is_dir():
        raise InputError(f"{where}: is a directory")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        raise InputError(f"{where}: directory {parent} does not exist")
    if not parent.is_dir():
        raise InputError(f"{where}: {parent} is not a directory")
    if append and p.exists():
        try:
            with open(p, "a", encoding="utf-8"):
                pass
        except OSError as exc:
            raise InputError(f"{where}: cannot append to it ({exc.strerror or exc})") from None
        return p
    why = _probe(parent)
    if why:
        raise InputError(f"{where}: cannot write in {parent} ({why})")
    return p


class OutputDir(click.ParamType):  # type: ignore[type-arg]  # generic only in click's stubs
    """A ``--out DIR`` option checked by :func:`check_output_dir` as it is parsed (value: str)."""

    name = "DIR"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> str:
        """The path unchanged, once it is known to be usable."""
        check_output_dir(value, _opt_name(param))
        return str(os.fspath(value))


class OutputFile(click.ParamType):  # type: ignore[type-arg]  # generic only in click's stubs
    """An output file option checked by :func:`check_output_file` as it is parsed (value: str).

    Args:
        suffixes: allowed suffixes, or None for any.
        allow_dash: ``-`` (stdout) is accepted as it is.
        append: the file is appended to (``--log``).
    """

    name = "FILE"

    def __init__(self, suffixes: Sequence[str] | None = None, *, allow_dash: bool = False,
                 append: bool = False) -> None:
        self.suffixes = tuple(suffixes) if suffixes is not None else None
        self.allow_dash = allow_dash
        self.append = append

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> str:
        """The path unchanged, once it is known to be usable."""
        if self.allow_dash and value == "-":
            return "-"
        check_output_file(value, _opt_name(param), self.suffixes, append=self.append)
        return str(os.fspath(value))


#: ``--seed``: a non-negative integer everywhere (numpy's SeedSequence takes no negative entropy).
SEED = click.IntRange(min=0)


def plural(n: int, word: str, many: str | None = None) -> str:
    """``1 action``, ``2 actions``, ``0 actions`` (``many`` for irregular plurals).

    >>> plural(1, "action"), plural(3, "mission item"), plural(2, "child", "children")
    ('1 action', '3 mission items', '2 children')
    """
    return f"{n} {word if n == 1 else (many or word + 's')}"
def _remember(ctx: click.Context, param: click.Parameter, value: Any) -> Any:
    if value is not None:
        ctx.meta[f"mavsurv.{param.name}"] = value
    return value


def signing_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``--signing-key FILE`` / ``--signing-passphrase TEXT`` (MAVLink 2 signing) for any vehicle command.

    The values go to the click context, not to the command's arguments, so a command
    only needs this decorator: :func:`signing_key_from_context` (and ``open_link``,
    which calls it) turns them into the key.  The passphrase may also come from the
    ``MAVSURV_SIGNING_PASSPHRASE`` environment variable (kept out of shell history).
    """
    fn = click.option("--signing-passphrase", "signing_passphrase", metavar="TEXT", default=None,
                      envvar="MAVSURV_SIGNING_PASSPHRASE", show_envvar=True, expose_value=False,
                      callback=_remember,
                      help="Sign with SHA-256(TEXT) as the key, as MAVProxy's 'signing setup TEXT' does.")(fn)
    return click.option("--signing-key", "signing_key_file", metavar="FILE", default=None,
                        type=click.Path(dir_okay=False), expose_value=False, callback=_remember,
                        help="Sign MAVLink 2 frames with this 32-byte key file (mode 0600); refuse unsigned ones.")(fn)


def signing_key_from_context() -> bytes | None:
    """The key given to the current command with :func:`signing_options` (None: no signing)."""
    ctx = click.get_current_context(silent=True)
    meta = ctx.meta if ctx is not None else {}
    return signing_key_from(meta.get("mavsurv.signing_key_file"), meta.get("mavsurv.signing_passphrase"))


def signing_key_from(signing_key_file: str | None, signing_passphrase: str | None) -> bytes | None:
    """The key of a key file or a passphrase (None: no signing); both at once is a usage error."""
    from mavsurv.errors import InputError
    from mavsurv.wire.signing import key_from_passphrase, read_key_file

    if signing_key_file is not None and signing_passphrase is not None:
        raise InputError("give --signing-key or --signing-passphrase, not both")
    if signing_key_file is not None:
        return read_key_file(signing_key_file)
    if signing_passphrase is not None:
        return key_from_passphrase(signing_passphrase)
    return None
