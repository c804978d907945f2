"""The pure core (survey, planning, mission) loads without pymavlink, mavsdk, click or matplotlib.

import-linter (``tests/architecture/test_layers.py``) checks the static import graph;
this checks what importing every core module really loads, in a fresh interpreter.
"""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import mavsurv.mission
import mavsurv.planning
import mavsurv.survey

CORE = ["mavsurv", "mavsurv.errors", "mavsurv.atomic"] + [
    m.name
    for pkg in (mavsurv.survey, mavsurv.planning, mavsurv.mission)
    for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + ".")
]


def test_core_list_covers_every_core_package() -> None:
    assert {"mavsurv.planning.planner", "mavsurv.mission.formats.qgc_plan", "mavsurv.survey.grid"} <= set(CORE)


def test_core_imports_no_mavlink_nor_click() -> None:
    code = (
        "import importlib, sys\n"
        f"for m in {CORE!r}: importlib.import_module(m)\n"
        "bad = {'pymavlink', 'mavsdk', 'click', 'matplotlib'} & {k.split('.')[0] for k in sys.modules}\n"
        "assert not bad, bad\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
