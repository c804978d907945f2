"""Seeded random survey maps, for testing the planners on maps they have never seen."""

from __future__ import annotations

import numpy as np

from mavsurv.errors import MapError
from mavsurv.survey.survey_map import SurveyMap

_ORIGIN = {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_m": 488.0}


def random_map(
    seed: int, *, rows: int = 6, cols: int = 6, n_targets: int = 3, max_no_fly: int = 4,
    horizon: int = 30, cell_size_m: float = 20.0, n_blocks: int = 0, max_block: int = 4,
) -> SurveyMap:
    """A valid random map: distinct start, end and targets, up to ``max_no_fly`` no-fly cells.

    With ``n_blocks`` > 0, that many rectangular no-fly blocks of 1..``max_block``
    cells a side are added (drawn after the cells, so ``n_blocks=0`` gives the maps
    it always gave); start, end and targets are drawn among the free cells.
    Draws again (from the same generator) until the map validates, e.g. until
    every target is reachable.
    """
    rng = np.random.default_rng(seed)
    n_cells = rows * cols
    for _ in range(1000):
        n_nf = int(rng.integers(0, max_no_fly + 1))
        if n_blocks > 0:
            blocked = _blocks(rng, rows, cols, n_blocks, max_block)
            free = np.asarray([i for i in range(n_cells) if (i // cols, i % cols) not in blocked])
            if free.size < 2 + n_targets + n_nf:
                continue
            cells = rng.choice(free, size=2 + n_targets + n_nf, replace=False)
        else:
            blocked = set()
            cells = rng.choice(n_cells, size=2 + n_targets + n_nf, replace=False)
        rc = [[int(c // cols), int(c % cols)] for c in cells]
        data = {
            "name": f"random-{rows}x{cols}-{seed}",
            "origin": dict(_ORIGIN), "cell_size_m": cell_size_m, "rows": rows, "cols": cols,
            "altitude_m": 30.0, "start": rc[0], "end": rc[1],
            "targets": [{"name": f"T{i + 1}", "cell": rc[2 + i]} for i in range(n_targets)],
            "no_fly": rc[2 + n_targets:] + sorted([list(c) for c in blocked]), "horizon": horizon,
        }
        try:
            return SurveyMap.from_dict(data)
        except MapError:
            continue
    raise RuntimeError(f"no valid random map found for seed {seed}")  # pragma: no cover


def random_patrol_map(
    seed: int, *, rows: int = 50, cols: int = 50, n_targets: int = 16, n_blocks: int = 6,
    max_block: int = 6, objective: str = "tour", weighted: bool = False, cell_size_m: float = 10.0,
    max_weight: int = 3,
) -> SurveyMap:
    """A valid random ``tour``/``patrol`` map with rectangular no-fly blocks (no end: it lands at the start).

    Blocks are ``n_blocks`` rectangles of 1..``max_block`` cells a side; targets
    and the start are drawn among the remaining cells; with ``weighted`` each
    target gets a weight drawn from {1, …, ``max_weight``} (default 3: the maps it always
    gave).  Draws again until the map validates (every target reachable).
    """
    rng = np.random.default_rng(seed)
    for _ in range(1000):
        blocked = _blocks(rng, rows, cols, n_blocks, max_block)
        free = [r * cols + c for r in range(rows) for c in range(cols) if (r, c) not in blocked]
        if len(free) < n_targets + 1:
            continue
        cells = rng.choice(np.asarray(free), size=n_targets + 1, replace=False)
        rc = [[int(c // cols), int(c % cols)] for c in cells]
        weights = rng.integers(1, max_weight + 1, size=n_targets) if weighted else np.ones(n_targets, dtype=int)
        data = {
            "name": f"random-{objective}-{rows}x{cols}-{n_targets}-{seed}",
            "origin": dict(_ORIGIN), "cell_size_m": cell_size_m, "rows": rows, "cols": cols,
            "altitude_m": 30.0, "start": rc[0], "objective": objective,
            "targets": [{"name": f"T{i + 1}", "cell": rc[1 + i], **({"weight": int(weights[i])} if weighted else {})}
                        for i in range(n_targets)],
            "no_fly": sorted([list(c) for c in blocked]),
        }
        try:
            return SurveyMap.from_dict(data)
        except MapError:
            continue
    raise RuntimeError(f"no valid random patrol map found for seed {seed}")  # pragma: no cover


def _blocks(rng: np.random.Generator, rows: int, cols: int, n_blocks: int, max_block: int) -> set[tuple[int, int]]:
    """``n_blocks`` rectangles of 1..``max_block`` cells a side, as a set of cells."""
    blocked: set[tuple[int, int]] = set()
    for _b in range(n_blocks):
        h, w = (int(v) for v in rng.integers(1, max_block + 1, size=2))
        r0, c0 = int(rng.integers(0, max(1, rows - h))), int(rng.integers(0, max(1, cols - w)))
        blocked.update((r, c) for r in range(r0, min(rows, r0 + h)) for c in range(c0, min(cols, c0 + w)))
    return blocked


def random_site_map(seed: int, *, rows: int = 25, cols: int = 25, n_targets: int = 6, horizon: int = 150,
                    max_states: int = 25_000_000) -> SurveyMap:
    """A site-scale route map: 20 m cells, 3-8 rectangular no-fly blocks of up to 5x5 cells and
    up to 6 single no-fly cells, the horizon cut to fit ``max_states`` (the planner's limit).
    """
    rng = np.random.default_rng([seed, rows, cols, n_targets])
    fit = max_states // (rows * cols * (1 << n_targets))
    return random_map(seed, rows=rows, cols=cols, n_targets=n_targets, max_no_fly=6, horizon=min(horizon, fit),
                      n_blocks=int(rng.integers(3, 9)), max_block=5)
