"""What a `plan` and a `reproduce` of the paper map import: nothing they do not use (issue 17, item 11).

Every import is start-up time of each run, and of the cold first run most of all:
scipy.ndimage (0.25 s) is only for reachability on grids beyond 10,000 cells,
scipy.optimize (0.2 s) only for ``reproduce --tune``, the plotting and solver
libraries only for the outputs and objectives that use them.  (shapely, 0.04 s, is
imported by every map load for site maps: left as it is.)
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "missions" / "paper-6x6.yaml"
UNUSED = ("scipy.ndimage", "scipy.optimize", "scipy.sparse.csgraph", "matplotlib", "ortools", "gymnasium",
          "elkai", "pymavlink", "mavsdk")
PROBE = """
import json, sys
from mavsurv.cli import main
try:
    main(sys.argv[1:], prog_name="mavsurv")
except SystemExit as e:
    assert not e.code, e.code
print(json.dumps(sorted(sys.modules)))
"""


def _modules(*args: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True, timeout=600,
                         cwd=ROOT, check=True).stdout
    return set(json.loads(out.splitlines()[-1]))


@pytest.mark.parametrize("args", [
    ("plan", "--grid", str(PAPER), "-q"),
    ("plan", "--grid", str(PAPER), "-q", "--method", "paper"),
    ("reproduce", "--grid", str(PAPER), "--trials", "2", "-q"),
], ids=["plan", "plan-paper", "reproduce"])
def test_the_route_commands_import_only_what_they_use(args: tuple[str, ...]) -> None:
    loaded = _modules(*args)
    assert "mavsurv.planning.learners.kernel" in loaded or "mavsurv.planning.learners.rtdp" in loaded
    unused = sorted(m for m in loaded if any(m == u or m.startswith(u + ".") for u in UNUSED))
    assert unused == []
