"""Benchmark of the fleet flight (issue 19 item 6, flight half): flown time lags against the plan, separation.

The scenarios are bench_fleet.py's (A: 100 x 100 cells of 10 m, 40 targets, 3 drones; B: 50 x 50,
20 weighted targets, 2 drones + 1 spare; endurance 1200 s, swap 180 s, seeded maps).  Per map:

* the default plan (``plan_fleet``, what ``mavsurv plan`` runs) flown on the emulated fleet
  (:func:`mavsurv.flight.fleet_fly.fly_fleet`, 3 vehicles on one UDP port, the emulator's
  speed-up ceiling) long enough for its steady-state window to hold one whole schedule period
  plus the worst planned lag; per target the measured worst revisit by any vehicle over that
  window, divided by the plan's time lag (the goal: within 5 %, ``|ratio - 1| <= 0.05``);
* the minimum separation over the whole flight (the goal: ``>= layer_m`` vertically or
  ``>= 10 m`` horizontally at every instant);
* with ``--fail``: vehicle 2 lands in the steady state; the wall time of the re-plan (goal < 5 s)
  and the flown lags after it against the new plan.

The machine's load (``os.getloadavg``) is printed beside each row.

    python3 benchmarks/bench_fleet_flight.py --scenarios B --fail     # one map, with a lost drone
    python3 benchmarks/bench_fleet_flight.py --json
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

_HERE = Path(__file__).resolve().parent


def _planning_bench() -> Any:
    spec = importlib.util.spec_from_file_location("bench_fleet", _HERE / "bench_fleet.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _hours(plan: Any, extra_s: float = 0.0) -> float:
    from mavsurv.flight.fleet_measure import steady_start_s

    start = steady_start_s([(s.takeoff_s, s.land_s) for s in plan.sorties], plan.schedule_period_s)
    return (start + plan.schedule_period_s + max(plan.time_lags_s.values()) + 120.0 + extra_s) / 3600.0


def run_one(name: str, seed: int, *, fail: bool, speedup: float) -> dict[str, Any]:
    from mavsurv.flight.fleet_fly import fly_fleet, one_vehicle_fewer
    from mavsurv.flight.fleet_replan import replanner
    from mavsurv.planning.fleet.plan import plan_fleet
    from mavsurv.survey.fleet_spec import FleetSpec

    bf = _planning_bench()
    sc = bf.SCENARIOS[name]
    smap = bf._map(sc, seed)
    spec = FleetSpec(drones=sc["drones"], endurance_s=bf.ENDURANCE_S, swap_s=bf.SWAP_S, spares=sc["spares"])
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    plan = plan_fleet(smap, spec, seed=seed)
    plan_s = time.perf_counter() - t0
    replan = replanner(smap, speed_m_s=plan.speed_m_s, hold_s=plan.hold_s, seed=seed)
    fail_at = None
    hours = _hours(plan)
    if fail:
        plan2 = replan(one_vehicle_fewer(spec))  # only to size the flight: the flight re-plans itself
        t_fail = hours * 3600.0 - 120.0
        fail_at = (2, t_fail)
        hours = (t_fail + 400.0) / 3600.0 + _hours(plan2, extra_s=max(s.land_s for s in plan2.sorties))
    rep = fly_fleet(plan, smap, hours=hours, speedup=speedup, fail=fail_at, replan=replan)
    row: dict[str, Any] = {"scenario": name, "seed": seed, "load_1min": round(load0, 2),
                           "load_1min_after": round(os.getloadavg()[0], 2), "plan_solver": plan.solver,
                           "plan_s": round(plan_s, 2), "hours_sim": round(hours, 3), "wall_s": round(rep.wall_s, 1),
                           "speedup": round(rep.effective_speedup, 1), "phases": []}
    for ph in rep.phases:
        ratios = [r["ratio"] for r in ph.targets.values() if r["ratio"] is not None]
        row["phases"].append({"name": ph.name, "solver": ph.solver, "window_s": round(ph.to_s - ph.from_s, 1),
                              "covers_period": ph.covers_period, "targets": len(ph.targets),
                              "measured": len(ratios), "worst_ratio": max(ratios, default=None),
                              "best_ratio": min(ratios, default=None), "within_5pct": ph.within_tolerance})
    sep = rep.separation
    row["separation"] = sep.to_dict()
    row["late_start_max_s"] = max((d["late_start_max_s"] or 0.0) for d in rep.drones)
    if rep.replan is not None:
        row["replan_wall_s"] = rep.replan["wall_s"]
        row["replan_solver"] = rep.replan["solver"]
    return row


def table(rows: list[dict[str, Any]]) -> str:
    out = ["scen seed load  phase       window_s  measured  worst/plan  best/plan  within5%  "
           "sep(h in layer, v min)  separated  re-plan s"]
    for r in rows:
        s = r["separation"]
        for ph in r["phases"]:
            h = s["min_horizontal_within_layer_m"]
            out.append(f"{r['scenario']:>4} {r['seed']:>4} {r['load_1min']:>4.1f}  {ph['name']:<11} "
                       f"{ph['window_s']:>8.0f}  {ph['measured']:>3}/{ph['targets']:<4} "
                       f"{ph['worst_ratio'] if ph['worst_ratio'] is not None else 'n/a':>10}  "
                       f"{ph['best_ratio'] if ph['best_ratio'] is not None else 'n/a':>9}  {ph['within_5pct']!s:>8}  "
                       f"{'-' if h is None else f'{h:.1f} m':>8}, {s['min_vertical_m']:.2f} m    "
                       f"{s['separated']!s:>9}  {r.get('replan_wall_s', '-')!s:>9}")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenarios", default="A,B")
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--fail", action="store_true", help="also lose vehicle 2 in the steady state and re-plan")
    ap.add_argument("--speedup", type=float, default=20.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = []
    for name in args.scenarios.split(","):
        for seed in range(args.seeds):
            row = run_one(name, seed, fail=args.fail, speedup=args.speedup)
            rows.append(row)
            print(json.dumps(row) if args.json else table([row]), flush=True)
    if not args.json and len(rows) > 1:
        print(table(rows))
    sys.exit(0)


if __name__ == "__main__":
    main()
