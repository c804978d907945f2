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
from mavsurv.cli.files import builder_flags, options_from_flags, require_expressible_loop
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
@click.option("--max-iterations", type=click.IntRange(min=1), default=None,
              help="Cap on the learner's iterations (default: the method's own cap).")
@click.option("--allow-partial", is_flag=True,
              help="Keep a capped, unconverged or end-missing plan (exit 0, with a warning) instead of "
                   "exit 1; a route that misses the end still gets no mission file.")
@click.option("--warm-start", "warm_path", type=click.Path(dir_okay=False),
              help="Re-plan a tour/patrol from an old plan's route.json (docs/replan.md); an old plan of "
                   "another grid: one warning line, then a cold plan.")
@click.option("--drones", type=click.IntRange(min=1), default=None,
              help="Plan a fleet of this many drones flying at once (overrides the map's fleet: block).")
@click.option("--endurance-s", "endurance_s", type=click.FloatRange(min=0, min_open=True), default=None,
              help="A fleet's longest sortie on one battery, seconds (overrides the map's fleet: block).")
@builder_flags
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
def plan_cmd(grid_path: str, method: str, seed: int, objective: str | None, out_dir: str | None, autopilot: str,
             no_smooth: bool, max_iterations: int | None, allow_partial: bool, warm_path: str | None,
             drones: int | None, endurance_s: float | None, as_json: bool, quiet: bool, **flags: Any) -> None:
    """Plan a route, tour or patrol over a map and print it.

    Optionally writes files (--out).

    Prints the route, its distance and mission time, its reward, the optimum (or an
    upper bound), the gap, the learner's iterations, and what produced the value
    (learner, fallback-exact or exact).  A capped or unconverged learner, or a route
    that misses the end, is one line on stderr and exit 1 unless --allow-partial;
    no mission is written for a route that misses the end.  The improved learner,
    when capped, falls back to the exact DP and says so.  Among routes of equal reward it flies the straightest one
    (fewest metres, then fewest turns) unless --no-smooth.  With --out DIR it
    writes route.json, route.png (the route on the grid), convergence.png (ΔV
    history with phase boundaries) and the mission as <name>.plan,
    <name>.waypoints, <name>.geojson and <name>.kml.

    A map with a fleet: block (or --drones N --endurance-s S) plans a fleet
    (docs/fleet.md): each drone's loop and targets, the relief schedule, the
    fleet-wide worst weighted time lag, a lower bound and the solver behind it.
    """
    from mavsurv.planning.mdp import check_size
    from mavsurv.planning.planner import plan

    smap = _load_map(grid_path, objective)
    options = options_from_flags(autopilot, **flags)  # checked before learning, not after
    require_expressible_loop(options, autopilot)  # with or without --out: the same answer
    if max_iterations is not None and smap.objective != "route":
        raise click.UsageError(f"--max-iterations is for the route objective, not {smap.objective}")
    from mavsurv.cli.fleet_plan import fleet_spec, plan_fleet_cmd

    spec = fleet_spec(smap, drones, endurance_s)
    if spec is not None:
        if warm_path is not None:
            raise click.UsageError("--warm-start re-plans one drone's loop; it does not take a fleet (yet)")
        plan_fleet_cmd(smap, spec, method, seed, out_dir, options, as_json, quiet)
        return
    warm = _warm_start(warm_path, smap, method) if warm_path is not None else None  # before any planning
    if smap.objective != "route":
        _plan_loop(smap, method, seed, out_dir, options, as_json, quiet, warm)
        return
    check_size(smap)  # a map too large for the route tables is refused before any output
    params = None
    if max_iterations is not None and method == "exact":
        raise click.UsageError("--max-iterations caps a learner; --method exact does not learn")
    if max_iterations is not None:
        from mavsurv.planning.planner import default_params

        params = default_params(method, max_steps=max_iterations)
    announce_compile(smap, [method])  # one line on stderr when numba compiles first (cold cache)
    with Progress(f"learning ({method})", 0 if method == "exact" else 1, quiet or as_json) as bar:
        result = plan(smap, method=method, seed=seed, params=params, progress=None if bar.quiet else bar,
                      smooth=not no_smooth)
        bar(bar.total)  # done: fill the bar (a converged learner stops far below its cap)
    # exit 1 before anything is written
    result.require_usable(allow_partial=allow_partial, hint="nothing written (--allow-partial keeps it)")
    for note in result.notes:
        click.echo(f"mavsurv: note: {note}", err=True)
    if result.problems:
        click.echo(f"mavsurv: warning: {result.shortfall()}; kept (--allow-partial)", err=True)
    route = result.route
    mission = _route_mission(result, options)

    written: list[Path] = []
    if out_dir is not None:
        written = _write_outputs(Path(out_dir), result, mission)

    if as_json:
        doc = route.to_dict()
        doc.pop("map", None)
        doc.update(result.summary())
        doc.update(_route_figures(route, mission))
        doc["map_name"] = smap.name
        doc["files"] = [str(p) for p in written]
        echo_json(doc)
        return
    for line in route_lines(result, mission):
        click.echo(line)
    for p in written:
        click.echo(f"wrote {p}")


def _route_mission(result: Any, options: Any) -> Any:
    """The mission of a plan, None (said on stderr) when its route does not land at the end."""
    from mavsurv.mission.builder import build_mission

    if not result.mission_ok:
        end = result.route.survey_map.end
        click.echo(f"mavsurv: note: no mission built: the route does not land at the end cell [{end[0]},{end[1]}]",
                   err=True)
        return None
    return build_mission(result.route, options)


def _route_figures(route: Any, mission: Any) -> dict[str, Any]:
    """Distance flown over the cells and the mission's estimated time (None without a mission)."""
    from mavsurv.mission.preflight import mission_time_s

    g = route.survey_map.grid
    dist = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(route.cells, route.cells[1:], strict=False))
    time_s = mission_time_s(mission) if mission is not None else math.nan
    return {"distance_m": round(dist * g.cell_size_m, 3),
            "mission_time_s": round(time_s, 3) if math.isfinite(time_s) else None,
            "cruise_speed_m_s": mission.cruise_speed_m_s if mission is not None else None}


def route_lines(result: Any, mission: Any) -> list[str]:
    """The text report of ``mavsurv plan`` for the route objective."""
    route = result.route
    smap = route.survey_map
    fig = _route_figures(route, mission)
    lines = [
        f"{smap.name}: method {route.method}, seed {route.seed}",
        f"route ({plural(len(route.cells) - 1, 'action')}): {_fmt_route(route.cells)}",
        f"targets visited: {', '.join(route.targets_visited) or 'none'}"
        f"{'' if route.reaches_end else '  (does NOT reach the end)'}",
        f"distance {fig['distance_m']:.0f} m"
        + (f", mission time about {fig['mission_time_s']:.0f} s at {fig['cruise_speed_m_s']:g} m/s"
           if fig["mission_time_s"] is not None else ", no mission"),
    ]
    gap = route.gap
    if math.isfinite(gap):
        lines.append(f"reward {route.reward:.2f}  optimum {route.optimal_reward:.2f}  "
                     f"gap {gap * 100:.2f} %  iterations {route.iterations:,}")
    else:
        lines.append(f"reward {route.reward:.2f}  upper bound {result.bound:.2f}  "
                     f"gap at most {result.gap_bound * 100:.2f} %  iterations {route.iterations:,}")
    lines.append("value: " + _provenance(result))
    return lines


def _provenance(result: Any) -> str:
    """What produced the value, and how far from optimal it can be."""
    trials = result.route.extra.get("trials")
    learner = "learner" + (f" (RTDP, {plural(trials, 'trial')})" if trials is not None else "")
    if result.source == "exact":
        return "exact (dynamic programming), proven optimal"
    if result.source == "fallback-exact":
        return (f"fallback-exact (dynamic programming), proven optimal; the learner was capped at reward "
                f"{result.route.extra['learner']['reward']:.2f}")
    if result.proven_optimal and result.bound_source.startswith("learned"):
        return f"{learner}, proven optimal (a greedy trial that changes no upper-bound value)"
    if result.bound_source == "dynamic programming":
        return f"{learner}; the optimum by dynamic programming, for reference"
    return f"{learner}, not converged; upper bound from its {result.bound_source}"


def _warm_start(path: str, smap: SurveyMap, method: str) -> Any:
    """The old plan to re-plan from, or None after one warning line (it cannot be used: a cold plan follows).

    A file that is not a route.json at all is an input error (exit 2), raised here, before planning.
    """
    from mavsurv.planning.patrol.warm import read_warm_start

    warm = read_warm_start(path)
    problem = warm.problem_for(smap, smap.objective)
    if not problem and method != "improved":
        problem = f"--warm-start re-plans with --method improved, not {method}"
    if problem:
        click.echo(f"mavsurv: warning: --warm-start {path} not used: {problem}; planning cold", err=True)
        return None
    from mavsurv.planning.patrol.patrol_learner import TREE_TARGETS

    if smap.objective == "patrol" and smap.n_targets > TREE_TARGETS and warm.pass_record is None:
        click.echo(f"mavsurv: warning: --warm-start {path}: {warm.pass_note}; re-planning the passes cold", err=True)
    return warm


def loop_plan(smap: SurveyMap, method: str, seed: int, options: Any, warm: Any = None) -> Any:
    """The tour/patrol plan of a map at the mission's speed and holds (refuses route-only methods).

    The plan ``upload``, ``fly`` and ``check`` make (:func:`mavsurv.mission.planned.plan_mission`);
    ``warm``: an old plan to re-plan from (:mod:`mavsurv.planning.patrol.replan`).
    """
    from mavsurv.mission.planned import plan_mission

    return plan_mission(smap, method=method, seed=seed, options=options, warm=warm).loop


def _plan_loop(smap: SurveyMap, method: str, seed: int, out_dir: str | None, options: Any, as_json: bool,
               quiet: bool, warm: Any = None) -> None:
    """``plan`` for the tour and patrol objectives."""
    with Progress(f"planning {smap.objective} ({method})", 0, quiet or as_json):
        lp = loop_plan(smap, method, seed, options, warm)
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
    if warm is not None:
        click.echo(_replan_line(lp))
    for p in written:
        click.echo(f"wrote {p}")


def _replan_line(lp: Any) -> str:
    """What the re-plan reused and the work it did (``stats``)."""
    st = lp.stats
    rep = st["warm_start"]
    changes = [f"{len(rep[k])} {k}" + (f" ({', '.join(rep[k])})" if rep[k] else "")
               for k in ("added", "dropped", "moved")]
    work = [plural(st.get("polish_rounds", 0), "polish round"),
            plural(st.get("dijkstra_sources", 0), "Dijkstra source")]
    if "bound_steps" in st:
        work.insert(1, plural(st["bound_steps"], "1-tree step"))
    if "lp_solves" in st:
        work.append(plural(st["lp_solves"], "LP solve") + (f" (from {plural(st['lp_seed_sets'], 'old cut set')})"
                                                          if st.get("lp_seed_sets") else ""))
    if st.get("pass_learner") == "seeded":
        work.append(plural(st["pass_trials"], "learner trial") + (" (seeded, stable)" if st["pass_converged"]
                                                                   else " (seeded, at its budget)"))
    elif "pass_trials" in st:
        work.append(plural(st["pass_trials"], "learner trial") + " (cold)")
    return f"re-planned from {rep['from']}: {', '.join(changes)}; work: {', '.join(work)}"


def _write_loop_outputs(out: Path, lp: Any, options: Any) -> list[Path]:
    """route.json (route + loop keys), the mission files and route.png (the loop, visits numbered)."""
    import json

    from mavsurv.mission import formats
    from mavsurv.mission.builder import build_mission
    from mavsurv.planning.patrol.loop_plot import plot_loop
    from mavsurv.planning.patrol.warm import RECORD_KEY, warm_record

    smap = lp.route.survey_map
    mission = build_mission(lp.route, options)
    doc = lp.route.to_dict()
    doc["extra"] = lp.to_dict()
    doc["extra"]["stats"] = {k: v for k, v in lp.stats.items() if k != "plan_time_s"}  # the file is reproducible
    doc["extra"][RECORD_KEY] = warm_record(lp)  # what `plan --warm-start` re-plans from
    out.mkdir(parents=True, exist_ok=True)
    atomic.write_text(out / "route.json", json.dumps(doc, indent=2, allow_nan=False) + "\n")
    written = [out / "route.json", *formats.export_all(mission, out, smap.name, smap)]
    plot_loop(lp, out / "route.png")
    written.append(out / "route.png")
    return written


def _write_outputs(out: Path, result: Any, mission: Any) -> list[Path]:
    """Write each file atomically (the mission was built first); no mission files without a mission."""
    from dataclasses import replace

    from mavsurv.mission import formats

    route = result.route
    smap = route.survey_map
    if mission is not None:
        from mavsurv.cli.common import echo_notes

        echo_notes(mission)  # e.g. acceptance radii capped to keep the no-fly margin
    route_text = replace(route, extra={**route.extra, **result.summary()}).to_json()
    out.mkdir(parents=True, exist_ok=True)
    atomic.write_text(out / "route.json", route_text)
    written = [out / "route.json", *(formats.export_all(mission, out, smap.name, smap) if mission is not None else [])]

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
    """Reproduce the paper's Table II on a map.

    The proposed method against the scheduled one.
    """
    import json

    from mavsurv.planning.reproduce import reproduce

    smap = _load_map(grid_path)
    announce_compile(smap, ("paper", "scheduled", "improved"), batch=True)  # the methods reproduce() runs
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
