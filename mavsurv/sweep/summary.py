"""summary.md of a sweep: a Table-II-style table per objective, one line per map and method.

Columns: jobs run and failed, the metric's mean ± std (ddof=1) over successful
jobs, the reference (optimum or bound), the mean gap, the share of optimal jobs
(gap ≤ :data:`~mavsurv.sweep.objectives.OPTIMAL_TOL`; for an objective measured
against a lower bound, the share that reached the bound, i.e. proven optimal), mean
iterations and the median job time.  Deterministic for given rows except the time column.
"""

from __future__ import annotations

import math
from typing import Any

from mavsurv.sweep.objectives import OBJECTIVES

_METRIC_LABEL = {"reward": "Reward", "loop_length_m": "Loop length (m)",
                 "worst_weighted_lag_s": "Worst weighted time lag (s)"}
_REF_LABEL = {"optimum": "Optimum", "lower_bound": "Lower bound"}


def quality_pct(objective: str, gap: Any) -> Any:
    """Quality in % of the reference (100 is best): 100 (1 - gap) for rewards, 100 / (1 + gap) for lengths."""
    obj = OBJECTIVES.get(objective)
    if obj is not None and not obj.higher_is_better:
        return 100.0 / (1.0 + gap)
    return 100.0 * (1.0 - gap)


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _fmt(x: float, spec: str) -> str:
    return "-" if not math.isfinite(x) else format(x, spec)


def summary_markdown(df: Any, *, title: str = "Sweep summary") -> str:
    """The summary of a results frame (:func:`mavsurv.sweep.results.to_frame`) as Markdown."""
    lines = [f"# {title}", ""]
    if df.empty:
        return "\n".join([*lines, "No jobs.", ""])
    n_fail = int((df["error"] != "").sum())
    maps = df["map"].nunique()
    lines += [f"{len(df)} jobs on {maps} map{'s' if maps != 1 else ''}, {n_fail} failed; "
              f"mavsurv {', '.join(sorted(df['mavsurv_version'].unique()))}.", ""]
    for objective, dfo in df.groupby("objective", sort=True):
        ok = dfo[dfo["error"] == ""]
        metric = str(ok["metric"].iloc[0]) if len(ok) else str(dfo["metric"].iloc[0])
        obj = OBJECTIVES.get(str(objective))
        ref = _REF_LABEL.get(obj.reference, obj.reference) if obj else "Reference"
        lines += [
            f"## Objective `{objective}`", "",
            f"| Map | Method | Jobs | Failed | {_METRIC_LABEL.get(metric, metric)} (mean ± std) | {ref} "
            f"| Mean gap | {'At the bound' if obj and obj.reference == 'lower_bound' else 'Optimal'} "
            "| Iterations (mean) | Time per job (median) |",
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for (map_name, method), g in dfo.groupby(["map", "method"], sort=True):
            good = g[g["error"] == ""]
            n = len(good)
            mean = float(good["value"].mean()) if n else math.nan
            std = float(good["value"].std(ddof=1)) if n > 1 else math.nan
            value = "-" if not n else f"{mean:.2f} ± {_fmt(std, '.2f')}" if n > 1 else f"{mean:.2f}"
            refv = float(good["reference"].mean()) if n else math.nan
            gap = float(good["gap"].mean()) if n else math.nan
            share = float(good["optimal"].mean()) if n else math.nan
            iters = float(good["iterations"].mean()) if n else math.nan
            med_ms = float(good["wall_s"].median()) * 1e3 if n else math.nan
            lines.append(
                f"| {map_name} | {method} | {len(g)} | {len(g) - n} | {value} | {_fmt(refv, '.2f')} "
                f"| {_fmt(gap * 100, '.2f')} % | {_fmt(share * 100, '.0f')} % | {_fmt(iters, ',.0f')} "
                f"| {_fmt(med_ms, '.1f')} ms |"
            )
        lines.append("")
    errors = df[df["error"] != ""]
    if len(errors):
        lines += ["## Failures", ""]
        for (map_name, err), g in errors.groupby(["map", "error"], sort=True):
            lines.append(f"- {map_name}: {len(g)} job{'s' if len(g) != 1 else ''}: {err}")
        lines.append("")
    return "\n".join(lines)


def plot_quality_vs_time(df: Any, path: Any) -> None:
    """Scatter of every successful job: quality (% of reference) against its wall time (log scale)."""
    from mavsurv import atomic

    plt = _pyplot()
    ok = df[df["error"] == ""]
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for method, g in ok.groupby("method", sort=True):
        q = [quality_pct(o, gp) for o, gp in zip(g["objective"], g["gap"], strict=True)]
        ax.scatter(g["wall_s"].clip(lower=1e-5) * 1e3, q, s=10, alpha=0.5, label=str(method))
    ax.set_xscale("log")
    ax.set_xlabel("time per job (ms, log scale)")
    ax.set_ylabel("quality (% of optimum or bound)")
    ax.set_title("Quality against time, every job")
    ax.grid(True, alpha=0.3)
    if len(ok):
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    atomic.write_with(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    plt.close(fig)


def plot_quality_per_map(df: Any, path: Any) -> None:
    """Bars of the mean quality (% of reference) per map and method, with ± std whiskers."""
    import numpy as np

    from mavsurv import atomic

    plt = _pyplot()
    ok = df[df["error"] == ""].copy()
    ok["quality"] = [quality_pct(o, gp) for o, gp in zip(ok["objective"], ok["gap"], strict=True)]
    maps = sorted(ok["map"].unique())
    methods = sorted(ok["method"].unique())
    fig, ax = plt.subplots(figsize=(max(6.4, 1.2 * len(maps) + 2), 4.2))
    width = 0.8 / max(1, len(methods))
    x = np.arange(len(maps))
    for i, method in enumerate(methods):
        g = ok[ok["method"] == method].groupby("map")["quality"]
        mean = g.mean().reindex(maps)
        std = g.std(ddof=1).reindex(maps).fillna(0.0)
        ax.bar(x + (i - (len(methods) - 1) / 2) * width, mean, width, yerr=std, capsize=2, label=method)
    ax.set_xticks(x, maps, rotation=20 if len(maps) > 4 else 0)
    low = float(ok["quality"].min()) if len(ok) else 0.0
    ax.set_ylim(max(0.0, min(90.0, low - 5.0)), 101.0)
    ax.set_ylabel("quality (% of optimum or bound)")
    ax.set_title("Mean quality per map (± std over seeds)")
    ax.grid(True, axis="y", alpha=0.3)
    if len(ok):
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    atomic.write_with(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    plt.close(fig)


def write_reports(df: Any, out: Any, *, plots: bool = True) -> list[Any]:
    """Write summary.md and (with ``plots``) quality_vs_time.png and quality_per_map.png; returns the paths."""
    from pathlib import Path

    from mavsurv import atomic

    out = Path(out)
    atomic.write_text(out / "summary.md", summary_markdown(df))
    paths = [out / "summary.md"]
    if plots and (df["error"] == "").any():
        plot_quality_vs_time(df, out / "quality_vs_time.png")
        plot_quality_per_map(df, out / "quality_per_map.png")
        paths += [out / "quality_vs_time.png", out / "quality_per_map.png"]
    return paths
