"""`reachable` without scipy on small grids: the same cells as scipy.ndimage's 4-connected labelling."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from mavsurv.survey.grid import SMALL_GRID_CELLS, GeoGrid, king_distance_grid, reachable

FOUR = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]])


def _grid(rows: int, cols: int) -> GeoGrid:
    return GeoGrid(lat_deg=47.4, lon_deg=8.5, alt_m=400.0, cell_size_m=10.0, rows=rows, cols=cols)


def _by_ndimage(rows: int, cols: int, blocked: list[tuple[int, int]], source: tuple[int, int]) -> np.ndarray:
    free = np.ones((rows, cols), dtype=bool)
    for c in blocked:
        free[c] = False
    labels, _ = ndimage.label(free, structure=FOUR)
    return labels == labels[source]


@pytest.mark.parametrize("seed", range(40))
def test_small_grids_match_ndimage_and_the_king_move_search(seed: int) -> None:
    rng = np.random.default_rng(seed)
    rows, cols = int(rng.integers(1, 40)), int(rng.integers(1, 40))
    density = rng.uniform(0.0, 0.6)  # up to mazes that split the grid into many parts
    cells = [(r, c) for r in range(rows) for c in range(cols)]
    blocked = [cells[i] for i in np.flatnonzero(rng.random(len(cells)) < density)]
    free_cells = sorted(set(cells) - set(blocked))
    if not free_cells:
        return
    source = free_cells[int(rng.integers(len(free_cells)))]
    got = reachable(_grid(rows, cols), source, blocked)
    assert np.array_equal(got, _by_ndimage(rows, cols, blocked, source))
    # and legal king moves (no corner cutting) reach exactly these cells
    assert np.array_equal(got, king_distance_grid(_grid(rows, cols), source, blocked) >= 0)


def test_a_large_grid_still_goes_through_ndimage() -> None:
    rows = cols = 120
    assert rows * cols > SMALL_GRID_CELLS
    wall = [(r, 60) for r in range(rows) if r != 7]  # one gap at row 7
    got = reachable(_grid(rows, cols), (0, 0), wall)
    assert np.array_equal(got, _by_ndimage(rows, cols, wall, (0, 0)))
    assert got.sum() == rows * cols - len(wall)
    closed = reachable(_grid(rows, cols), (0, 0), [*wall, (7, 60)])
    assert closed.sum() == rows * 60 and not closed[:, 61:].any()


def test_a_blocked_source_reaches_nothing() -> None:
    assert not reachable(_grid(5, 5), (2, 2), [(2, 2)]).any()
