"""Shared helpers of the sweep tests: maps, a failing map, running the CLI in a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MISSIONS = ROOT / "missions"
MEASURED = ("wall_s", "peak_rss_mb", "host")

#: Parses, but has 100 x 2^16 x 200 states: the route planner refuses it at run time (MapError).
TOO_BIG_MAP = """\
name: too-big
origin: {lat_deg: 47.0, lon_deg: 8.0, alt_m: 400.0}
cell_size_m: 10
rows: 10
cols: 10
altitude_m: 30
start: [0, 0]
end: [9, 9]
targets:
""" + "".join(f"  - {{name: t{i}, cell: [{1 + i // 8}, {i % 8}]}}\n" for i in range(16)) + "horizon: 200\n"


@pytest.fixture()
def too_big_map(tmp_path: Path) -> Path:
    p = tmp_path / "too-big.yaml"
    p.write_text(TOO_BIG_MAP)
    return p


def cli_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def run_cli(*args: str, timeout_s: float = 180) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mavsurv", *args], cwd=ROOT, env=cli_env(), capture_output=True,
                          text=True, timeout=timeout_s, check=False)


def comparable(df):  # the columns a job's result decides (not how it was measured)
    return df.drop(columns=list(MEASURED)).sort_values(["map", "objective", "method", "seed"]).reset_index(drop=True)
