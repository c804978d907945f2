"""The ``--grid`` planning options of ``check``, ``upload`` and ``fly``, and the plan they make.

One decorator (:func:`grid_options`: ``--method``, ``--seed``, ``--objective`` and the
mission-builder flags, with one set of defaults) and one function (:func:`plan_grid`,
which calls :func:`mavsurv.mission.planned.plan_mission`), so that the three commands plan
and build the same mission from the same command line.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import click
from click.core import ParameterSource

from mavsurv.cli.common import SEED
from mavsurv.cli.files import BUILDER_KEYS, builder_flags
from mavsurv.cli.plan import METHOD_NAMES

#: ``--autopilot`` of upload and check: the mission numbering (auto = the vehicle's; px4 offline).
AUTOPILOT_NUMBERING = click.Choice(["auto", "px4", "ardupilot"])


def grid_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """The planner flags plus the mission-builder flags of ``export``/``plan`` (all with --grid only)."""
    fn = builder_flags(fn)
    fn = click.option("--seed", default=0, show_default=True, type=SEED, help="Planner seed (with --grid).")(fn)
    fn = click.option("--objective", type=click.Choice(["route", "tour", "patrol"]), default=None,
                      help="Planner objective (with --grid; default the map's).")(fn)
    return click.option("--method", default="improved", show_default=True, type=click.Choice(METHOD_NAMES),
                        help="Planner method (with --grid).")(fn)


# Named in this order in the refusal message (the commonest first).
_GRID_ONLY = ("loop", "hold_s", "method", "seed", "objective",
              *(k for k in BUILDER_KEYS if k not in ("loop", "hold_s")))
_GIVEN = (ParameterSource.COMMANDLINE, ParameterSource.ENVIRONMENT)


def check_source(mission_file: str | None, grid: str | None) -> None:
    """Exactly one mission source; the planner/builder flags only with --grid (a file is used as it is)."""
    if (mission_file is None) == (grid is None):
        raise click.UsageError("give either a MISSION_FILE or --grid MAP (exactly one)")
    if mission_file is None:
        return
    ctx = click.get_current_context()
    # Given on the command line (or by an env var), even when equal to the default: still ignored, so refused.
    given = [f"--{name.replace('_', '-')}" for name in _GRID_ONLY
             if ctx.get_parameter_source(name) in _GIVEN]
    if given:
        verb = "applies" if len(given) == 1 else "apply"
        raise click.UsageError(f"{', '.join(given)} only {verb} to --grid, not to a MISSION_FILE ({mission_file}), "
                               "which is used as it is")


def options_autopilot(autopilot: str | None) -> str:
    """The numbering the builder flags are checked with before the vehicle is known.

    ``auto`` checks them as for ArduPilot, which expresses every option (``--loop forever``,
    terrain altitudes); the vehicle's numbering then decides (:func:`numbering`).
    """
    return "ardupilot" if autopilot in (None, "auto") else autopilot


def numbering(autopilot: str | None, vehicle: str | None) -> Any:
    """The mission's numbering: the one asked for, else the vehicle's, else PX4's (no vehicle, or an unknown one)."""
    flavour = vehicle if autopilot in (None, "auto") else autopilot
    return flavour if flavour in ("px4", "ardupilot") else "px4"


def plan_grid(grid: str, method: str, seed: int, objective: str | None, options: Any) -> Any:
    """The :class:`~mavsurv.mission.planned.PlannedMission` of a map file (its own objective unless given)."""
    from mavsurv.mission.planned import plan_mission
    from mavsurv.survey.survey_map import SurveyMap

    smap = SurveyMap.from_yaml(grid, objective=objective)
    if smap.fleet is not None:  # one drone's loop is not what a fleet flies: check and upload must not judge it
        raise click.UsageError(f"{grid} has a fleet: block: plan it with `mavsurv plan --grid {grid} --out DIR`, "
                               "then check DIR's missions one by one or `mavsurv upload --fleet DIR`")
    planned = plan_mission(smap, method=method, seed=seed, options=options)
    for note in planned.notes:
        click.echo(f"mavsurv: note: {note}", err=True)
    return planned
