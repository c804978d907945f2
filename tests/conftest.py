"""Shared fixtures: paths to the bundled maps; and a guard that the suite leaves the user's out/ alone."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = ROOT / "missions"
_OUT_KEY = pytest.StashKey[object]()


def out_snapshot(out: Path = ROOT / "out") -> object:
    """What ``out`` holds: every path under it with its size and modification time (None: absent)."""
    if not out.exists():
        return None
    return sorted((str(p.relative_to(out)), st.st_size, st.st_mtime_ns)
                  for p in out.rglob("*") for st in [p.lstat()])


def pytest_sessionstart(session: pytest.Session) -> None:
    """Note the repository's out/ (the user's results: README's first line writes there)."""
    if not hasattr(session.config, "workerinput"):  # the controller only, not each xdist worker
        session.stash[_OUT_KEY] = out_snapshot()


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Fail the run if a test wrote into (or deleted from) the repository's out/: tests use tmp_path."""
    if _OUT_KEY not in session.stash:
        return
    before, after = session.stash[_OUT_KEY], out_snapshot()
    if after != before:
        old, new = set(before or []), set(after or [])
        changed = sorted({entry[0] for entry in old ^ new})
        session.config.get_terminal_writer().line(
            f"mavsurv tests: the run changed {ROOT / 'out'} ({', '.join(changed[:5]) or 'created or removed'}"
            f"{' ...' if len(changed) > 5 else ''}); tests must write only into temporary folders", red=True)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


@pytest.fixture(scope="session")
def paper_map_path() -> Path:
    """The paper's 6x6 map."""
    return MISSIONS / "paper-6x6.yaml"


@pytest.fixture(scope="session")
def paper_map(paper_map_path: Path):
    """The paper's 6x6 map, loaded."""
    from mavsurv.survey.survey_map import SurveyMap

    return SurveyMap.from_yaml(paper_map_path)


@pytest.fixture(scope="session")
def hofmatt_yaml(tmp_path_factory) -> Path:
    """The bundled Hofmatt site (missions/sites) built into a map.yaml, as docs/sites.md builds it."""
    from click.testing import CliRunner

    from mavsurv.cli import main

    site = MISSIONS / "sites"
    out = tmp_path_factory.mktemp("site") / "hofmatt.yaml"
    res = CliRunner().invoke(main, [
        "site", "build", "--area", str(site / "hofmatt-area.kml"), "--no-fly", str(site / "hofmatt-farmyard.geojson"),
        "--no-fly", str(site / "hofmatt-mast.plan"), "--targets", str(site / "hofmatt-targets.csv"),
        "--cell-size-m", "20", "-o", str(out)])
    assert res.exit_code == 0, res.output
    return out
