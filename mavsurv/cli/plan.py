"""``mavsurv plan`` and ``mavsurv reproduce``: learn a patrol route, reproduce Table II."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import click

from mavsurv import atomic
from mavsurv.cli import main
from mavsurv.cli.common import SEED, OutputDir, Progress, echo_json, plural
from mavsurv.cli.files import builder_flags, options_from_flags
from mavsurv.cli.first_run import announce_compile
from mavsurv.survey.survey_map import SurveyMap

#: The planner's methods (checked against mavsurv.planning.planner.METHODS by a test); kept
#: literal so that ``--help`` does not import the learners.
METHOD_NAMES = ("improved", "paper", "scheduled", "exact")


def _load_map(path: str, objective: str | None = None) -> SurveyMap:
    return SurveyMap.from_yaml(path, objective=objective)


def _fmt_route(cells: Any) -> str:
    return " -> ".join(f"[{r},{c}]" for r, c in cells)


@main.command("plan")
@click.option("--grid", "grid_path", required=True, type=click.Path(dir_okay=False),
              help="Map file (map.yaml).")
@click.option("--method", default="improved", show_default=True, type=click.Choice(METHOD_NAMES),
              help="improved (default), paper (literal Lee & Cha), scheduled (Junell et al.), exact (DP).")
@click.option("--seed", default=0, show_default=True, type=SEED, help="Random seed.")
@click.option("--objective", type=click.Choice(["route", "tour", "patrol"]), default=None,
              help="route (the paper's pass), tour (shortest loop), patrol (smallest weighted time lag); "
                   "default: the map's objective.")
@click.option("--out", "out_dir", type=OutputDir(),
              help="Write route.json, plots and mission files here.")
@click.option("--autopilot", type=click.Choice(["px4", "ardupilot"]), default="px4", show_default=True,
              help="Numbering of the exported mission files.")
@click.option("--no-smooth", is_flag=True,
              help="Fly the learned route as is, not the straightest one of the same reward.")
@builder_flags
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
def plan_cmd(grid_path: str, method: str, seed: int, objective: str | None, out_dir: str | None, autopilot: str,
             no_smooth: bool, as_json: bool, quiet: bool, **flags: Any) -> None:
    """Learn a patrol route over a map and print it (optionally write files).

    Prints the route, its reward, the exact optimum, the gap and the learner's
    iterations.  Among routes of equal reward it flies the straightest one
    (fewest metres, then fewest turns) unless --no-smooth.  With --out DIR it
    writes route.json, route.png (the route on the grid), convergence.png (ΔV
    history with phase boundaries) and the mission as <name>.plan,
    <name>.waypoints, <name>.geojson and <name>.kml.
    """
    from mavsurv.planning.mdp import check_size
    from mavsurv.planning.planner import plan

    smap = _load_map(grid_path, objective)
    options = options_from_flags(autopilot, **flags)  # checked before learning, not after
    if smap.objective != "route":
        _plan_loop(smap, method, seed, out_dir, options, as_json, quiet)
        return
    check_size(smap)  # a map too large for the route tables is refused before any output
    announce_compile(smap, [method])  # one line on stderr when numba compiles first (cold cache)
    with Progress(f"learning ({method})", 0 if method == "exact" else 1, quiet or as_json) as bar:
        result = plan(smap, method=method, seed=seed, progress=None if bar.quiet else bar,
                      smooth=not no_smooth)
    route = result.route

    written: list[Path] = []
    if out_dir is not None:
        written = _write_outputs(Path(out_dir), result, options)

    if as_json:
        doc = route.to_dict()
        doc.pop("map", None)
        doc["map_name"] = smap.name
        doc["files"] = [str(p) for p in written]
        echo_json(doc)
        return
    gap = route.gap
    click.echo(f"{smap.name}: method {route.method}, seed {route.seed}")
    click.echo(f"route ({plural(len(route.cells) - 1, 'action')}): {_fmt_route(route.cells)}")
    click.echo(f"targets visited: {', '.join(route.targets_visited) or 'none'}"
               f"{'' if route.reaches_end else '  (does NOT reach the end)'}")
    click.echo(
        f"reward {route.reward:.2f}  optimum {route.optimal_reward:.2f}  "
        f"gap {gap * 100:.2f} %  iterations {route.iterations:,}"
        if math.isfinite(gap) else f"reward {route.reward:.2f}  iterations {route.iterations:,}"
    )
    for p in written:
        click.echo(f"wrote {p}")


def loop_plan(smap: SurveyMap, method: str, seed: int, options: Any) -> Any:
    """The tour/patrol plan of a map at the mission's speed and holds (refuses route-only methods)."""
    from mavsurv.errors import InputError
    from mavsurv.planning.patrol import plan_loop

    if method not in ("improved", "exact"):
        raise InputError(f"--method {method} is for the route objective; {smap.objective} takes improved or exact")
    return plan_loop(smap, method=method, seed=seed, speed_m_s=options.speed_m_s, hold_s=options.hold_s)


def _plan_loop(smap: SurveyMap, method: str, seed: int, out_dir: str | None, options: Any, as_json: bool,
               quiet: bool) -> None:
    """``plan`` for the tour and patrol objectives."""
    with Progress(f"planning {smap.objective} ({method})", 0, quiet or as_json):
        lp = loop_plan(smap, method, seed, options)
    route = lp.route
    written: list[Path] = []
    if out_dir is not None:
        written = _write_loop_outputs(Path(out_dir), lp, options)
    if as_json:
        doc = route.to_dict()
        doc.pop("map", None)
        doc.update(lp.to_dict())
        doc["map_name"] = smap.name
        doc["files"] = [str(p) for p in written]
        echo_json(doc)
        return
    click.echo(f"{smap.name}: objective {lp.objective}, method {lp.method} ({lp.solver}), seed {seed}")
    for line in lp.summary_lines():
        click.echo(line)
    for p in written:
        click.echo(f"wrote {p}")


def _write_loop_outputs(out: Path, lp: Any, options: Any) -> list[Path]:
    """route.json (route + loop keys), the mission files and route.png (the loop, visits numbered)."""
    import json

    from mavsurv.mission import formats
    from mavsurv.mission.builder import build_mission
    from mavsurv.planning.patrol.loop_plot import plot_loop

    smap = lp.route.survey_map
    mission = build_mission(lp.route, options)
    doc = lp.route.to_dict()
    doc["extra"] = lp.to_dict()
    doc["extra"]["stats"] = {k: v for k, v in lp.stats.items() if k != "plan_time_s"}  # the file is reproducible
    out.mkdir(parents=True, exist_ok=True)
    atomic.write_text(out / "route.json", json.dumps(doc, indent=2, allow_nan=False) + "\n")
    written = [out / "route.json", *formats.export_all(mission, out, smap.name)]
    plot_loop(lp, out / "route.png")
    written.append(out / "route.png")
    return written


def _write_outputs(out: Path, result: Any, options: Any) -> list[Path]:
    """Build everything that can fail first, then write each file atomically."""
    from mavsurv.mission import formats
    from mavsurv.mission.builder import build_mission

    route = result.route
    smap = route.survey_map
    mission = build_mission(route, options)
    from mavsurv.cli.common import echo_notes

    echo_notes(mission)  # e.g. acceptance radii capped to keep the no-fly margin
    route_text = route.to_json()
    out.mkdir(parents=True, exist_ok=True)
    atomic.write_text(out / "route.json", route_text)
    written = [out / "route.json", *formats.export_all(mission, out, smap.name)]

    from mavsurv.planning.plots import plot_history, plot_route

    plot_route(smap, route.cells, out / "route.png",
               title=f"{smap.name}: {route.method} (seed {route.seed})", reward=route.reward)
    written.append(out / "route.png")
    if result.history is not None:
        plot_history(result.history, out / "convergence.png",
                     title=f"{smap.name}: {route.method} (seed {route.seed}) — ΔV and convergence criteria")
        written.append(out / "convergence.png")
    return written


@main.command("reproduce")
@click.option("--grid", "grid_path", required=True, type=click.Path(dir_okay=False), help="Map file.")
@click.option("--trials", default=500, show_default=True, type=click.IntRange(min=1), help="Trials per method.")
@click.option("--seed", default=0, show_default=True, type=SEED, help="Base seed.")
@click.option("--tune", is_flag=True, help="Tune (C_lr, C_avg, C_std) by Nelder-Mead first.")
@click.option("--workers", type=click.IntRange(min=1), default=None, help="Worker threads (default: all cores).")
@click.option("--out", "out_dir", type=OutputDir(), help="Write table.md and table.json here.")
@click.option("--json", "as_json", is_flag=True, help="Print the result as one JSON object.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
def reproduce_cmd(grid_path: str, trials: int, seed: int, tune: bool, workers: int | None,
                  out_dir: str | None, as_json: bool, quiet: bool) -> None:
    """Reproduce the paper's Table II (proposed vs scheduled) on a map."""
    import json

    from mavsurv.planning.reproduce import reproduce

    smap = _load_map(grid_path)
    announce_compile(smap, ("paper", "scheduled", "improved"))  # the methods reproduce() runs
    with Progress("reproducing", trials, quiet or as_json) as bar:
        res = reproduce(smap, trials=trials, seed=seed, workers=workers, tune=tune,
                        progress=None if bar.quiet else bar)
    md = res.to_markdown()
    doc = res.to_dict()
    if out_dir is not None:
        out = Path(out_dir)
        atomic.write_text(out / "table.md", md + ("" if md.endswith("\n") else "\n"))
        atomic.write_text(out / "table.json", json.dumps(doc, indent=2, allow_nan=False) + "\n")
    if as_json:
        echo_json(doc)
    else:
        click.echo(md)
        if out_dir is not None:
            click.echo(f"wrote {os.path.join(out_dir, 'table.md')} and table.json")
