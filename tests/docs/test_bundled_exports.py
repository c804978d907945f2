"""The exports shipped beside each bundled map (``missions/NAME/``) are what ``plan --out`` writes today.

The README and the docs point users at these files (``upload missions/paper-6x6/paper-6x6.plan``);
a planner or exporter change that leaves them behind would ship a mission the product no longer
makes.  Compared: every text file (the mission in each format and ``route.json``), byte for byte;
the plots are left out (their bytes depend on matplotlib's version, not on the plan).
Regenerate with ``mavsurv plan --grid missions/NAME.yaml --out missions/NAME``.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main

ROOT = Path(__file__).resolve().parents[2]
MISSIONS = ROOT / "missions"
BUNDLED = sorted(p.name for p in MISSIONS.iterdir() if p.is_dir() and (MISSIONS / f"{p.name}.yaml").exists())
TEXT_SUFFIXES = {".plan", ".waypoints", ".geojson", ".kml", ".json"}


def test_every_bundled_map_with_an_export_folder_is_checked():
    assert BUNDLED == ["campus-10x10", "estate-50x50", "harbour-8x8", "harbour-patrol-12x12", "nofly-6x6",
                       "paper-6x6"]


@pytest.mark.parametrize("name", BUNDLED)
def test_the_shipped_exports_equal_a_fresh_plan(name, tmp_path):
    out = tmp_path / name
    res = CliRunner().invoke(main, ["plan", "--grid", str(MISSIONS / f"{name}.yaml"), "--out", str(out), "-q"],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.stderr
    shipped = sorted(p.name for p in (MISSIONS / name).iterdir())
    assert sorted(p.name for p in out.iterdir()) == shipped
    texts = [n for n in shipped if Path(n).suffix in TEXT_SUFFIXES]
    assert {Path(n).suffix for n in texts} == TEXT_SUFFIXES
    stale = [n for n in texts if (out / n).read_bytes() != (MISSIONS / name / n).read_bytes()]
    assert not stale, f"missions/{name}/: {stale} differ from plan --out; regenerate them"
