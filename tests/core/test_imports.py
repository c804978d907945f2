"""The pure core must not import pymavlink, mavsdk or click (checked in a fresh interpreter)."""

from __future__ import annotations

import subprocess
import sys

CORE = [
    "mavsurv", "mavsurv.grid", "mavsurv.survey_map", "mavsurv.mdp", "mavsurv.route",
    "mavsurv.mission", "mavsurv.errors", "mavsurv.atomic",
]
OPTIONAL_CORE = [
    "mavsurv.env", "mavsurv.learners", "mavsurv.convergence", "mavsurv.planner", "mavsurv.tune",
    "mavsurv.reproduce", "mavsurv.mission_builder", "mavsurv.fence", "mavsurv.formats",
    "mavsurv.timelag",
]


def test_core_imports_no_mavlink_nor_click() -> None:
    code = (
        "import importlib, sys\n"
        f"for m in {CORE!r}: importlib.import_module(m)\n"
        f"for m in {OPTIONAL_CORE!r}:\n"
        "    importlib.import_module(m)\n"
        "bad = {'pymavlink', 'mavsdk', 'click', 'matplotlib'} & {k.split('.')[0] for k in sys.modules}\n"
        "assert not bad, bad\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]

