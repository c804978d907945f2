"""``mavsurv upload --fleet DIR``: the CLI side of :mod:`mavsurv.link.fleet_upload` (options in ``upload``).

Output: one line per vehicle that holds its mission on stdout; one ``mavsurv: error: sysid K (...): ...``
line per vehicle that failed on stderr, then one summary line.  Exit status:

* 0: every vehicle holds its mission (and, unless ``--no-start``, was started);
* 2: bad input before any vehicle was contacted (a broken fleet.json, a missing mission file,
  a wrong number of ``--udp`` addresses);
* ``10 + N``: N vehicles failed (11: one failed, 12: two, ...); the others still hold their missions.
  :data:`FAILED_BASE` is the 10.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from mavsurv.cli.common import signing_key_from_context

#: Exit status of a fleet upload in which N vehicles failed: FAILED_BASE + N.
FAILED_BASE = 10


def fleet_upload(fleet_dir: str, udp: tuple[str, ...], *, start: bool, start_partial: bool, time_scale: float,
                 fence: bool, verify: bool, timeout_s: float, retries: int, ready_timeout_s: float, quiet: bool,
                 pre: dict[str, Any]) -> None:
    """Run ``upload --fleet`` and exit with the status of the module text."""
    from mavsurv.cli.check import limits_from_flags
    from mavsurv.cli.link_options import link_params, say
    from mavsurv.link.address import parse_address, resolve
    from mavsurv.link.fleet_upload import fleet_jobs, upload_fleet
    from mavsurv.mission.fleet_files import FLEET_FILE, read_fleet_file

    if not udp:
        raise click.UsageError("--fleet needs --udp HOST:PORT (one for all vehicles, or one per vehicle)")
    path = Path(fleet_dir)
    fleet_json = path / FLEET_FILE if path.is_dir() else path
    if not fleet_json.exists():
        raise click.UsageError(f"--fleet {fleet_dir}: no {FLEET_FILE} there (write it with plan --out DIR)")
    addresses = [resolve(parse_address("udp", a)) for a in udp]
    limits = limits_from_flags(pre)
    ff = read_fleet_file(fleet_json)
    jobs = fleet_jobs(ff, addresses)  # every mission file read before any vehicle is contacted
    results = upload_fleet(jobs, timeout_s=timeout_s, params=link_params(timeout_s, retries), limits=limits,
                           fence=fence, verify=verify, start=start, start_partial=start_partial,
                           time_scale=time_scale, ready_timeout_s=ready_timeout_s, force=bool(pre.get("force")),
                           signing_key=signing_key_from_context(), status=say(quiet))
    failed = [r for r in results if r.failed]
    for r in results:
        if not r.failed:
            click.echo(r.line())
    for r in failed:
        click.echo(f"mavsurv: error: {r.line()}", err=True)
    if failed:
        who = ", ".join(str(r.job.sysid) for r in failed)
        click.echo(f"mavsurv: error: {len(failed)} of {len(results)} vehicles failed (sysid {who}); "
                   f"exit {FAILED_BASE + len(failed)} = {FAILED_BASE} + vehicles failed", err=True)
        click.get_current_context().exit(FAILED_BASE + len(failed))


def checked_fleet_upload(fleet_dir: str, mission_file: str | None, grid: str | None, udp: tuple[str, ...],
                         no_start: bool, start_partial: bool, time_scale: float, fence: bool, no_verify: bool,
                         timeout_s: float, retries: int, ready_timeout_s: float, quiet: bool, pre: dict[str, Any],
                         not_with_fleet: dict[str, Any], flags: dict[str, Any]) -> None:
    """``upload --fleet``: refuse what does not go with it, then :func:`mavsurv.cli.fleet_upload.fleet_upload`."""
    from mavsurv.cli.files import _given_builder_flags

    if mission_file is not None or grid is not None:
        raise click.UsageError("--fleet DIR takes its missions from DIR; give no MISSION_FILE or --grid")
    given = [k for k, v in not_with_fleet.items() if v is not None] + _given_builder_flags(flags)
    if given:
        raise click.UsageError(f"{', '.join(given)} cannot be used with --fleet (one --udp per vehicle or one "
                               "for all; the missions are the files in DIR)")
    fleet_upload(fleet_dir, udp, start=not no_start, start_partial=start_partial, time_scale=time_scale,
                 fence=fence, verify=not no_verify, timeout_s=timeout_s, retries=retries,
                 ready_timeout_s=ready_timeout_s, quiet=quiet, pre=pre)
