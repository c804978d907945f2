"""``mavsurv site build --png``: the grid drawn over the real shapes; nothing written on bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from click.testing import CliRunner
from matplotlib.image import imread

from mavsurv.cli import main

ROOT = Path(__file__).resolve().parents[2]
SITE = ROOT / "missions" / "sites"
HOFMATT = ["--area", str(SITE / "hofmatt-area.kml"), "--no-fly", str(SITE / "hofmatt-farmyard.geojson"),
           "--no-fly", str(SITE / "hofmatt-mast.plan"), "--targets", str(SITE / "hofmatt-targets.csv"),
           "--cell-size-m", "20"]


def _near(img, rgb, tol=0.06):
    return int((np.abs(img[:, :, :3] - np.array(rgb)).max(axis=2) < tol).sum())


def test_the_preview_is_written_with_the_grid_zones_and_targets(tmp_path):
    out, png = tmp_path / "h.yaml", tmp_path / "h.png"
    res = CliRunner().invoke(main, ["site", "build", *HOFMATT, "-o", str(out), "--png", str(png)])
    assert res.exit_code == 0, res.output
    assert res.output.splitlines()[-1] == f"wrote {png}"
    assert out.is_file()
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    img = imread(png)
    assert img.shape == (800, 800, 4)
    # no-fly cells: grey 0.55 at alpha 0.8 over white = 0.64; zones: tab:red at alpha 0.35 over the grey or white;
    # targets: tab:orange stars.  Each covers a real part of the picture.
    assert _near(img, (0.64, 0.64, 0.64)) > 20_000
    red_on_grey = 0.65 * 0.64 + 0.35 * np.array((0.839, 0.153, 0.157))
    red_on_white = 0.65 + 0.35 * np.array((0.839, 0.153, 0.157))
    assert _near(img, red_on_grey) + _near(img, red_on_white) > 2_000
    assert _near(img, (1.0, 0.498, 0.055)) > 12 * 10


def test_a_site_without_zones_differs_from_one_with_them(tmp_path):
    """The picture shows the zones: the same area and targets without --no-fly draw no red."""
    png = tmp_path / "plain.png"
    args = ["--area", str(SITE / "hofmatt-area.kml"), "--targets", str(SITE / "hofmatt-targets.csv"),
            "--cell-size-m", "20"]
    res = CliRunner().invoke(main, ["site", "build", *args, "-o", str(tmp_path / "p.yaml"), "--png", str(png)])
    assert res.exit_code == 0, res.output
    img = imread(png)
    red_on_grey = 0.65 * 0.64 + 0.35 * np.array((0.839, 0.153, 0.157))
    red_on_white = 0.65 + 0.35 * np.array((0.839, 0.153, 0.157))
    assert img.shape == (800, 800, 4) and _near(img, red_on_grey) + _near(img, red_on_white) == 0
    assert _near(img, (0.64, 0.64, 0.64)) > 5_000  # the cells along the edge are still no-fly


def test_bad_input_writes_neither_map_nor_png(tmp_path):
    out, png = tmp_path / "bad.yaml", tmp_path / "bad.png"
    bad = ["--area", str(ROOT / "tests/data/bad-geodata/self-intersecting.geojson"),
           "--targets", str(ROOT / "tests/data/sites/targets.csv"), "--cell-size-m", "10"]
    res = CliRunner().invoke(main, ["site", "build", *bad, "-o", str(out), "--png", str(png)])
    assert res.exit_code == 2
    assert "self-intersecting polygon" in res.output
    res = CliRunner().invoke(main, ["site", "build", *HOFMATT, "-o", str(out), "--png", str(tmp_path / "h.jpg")])
    assert res.exit_code == 2
    assert "--png" in res.output and ".png" in res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == []
