"""Seeded changes to a site map: a target added, moved or removed, a weight changed, a no-fly block added.

What a re-plan (``mavsurv plan --warm-start``) is tested and benchmarked on
(``tests/planning/test_warm_start.py``, ``benchmarks/bench_warm_start.py``).
Same map, kind and seed, same changed map; the change is drawn again (from the same
generator) until the map validates, e.g. until every target is still reachable.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import numpy as np

from mavsurv.errors import MapError
from mavsurv.survey.grid import Cell
from mavsurv.survey.survey_map import SurveyMap

SITE_CHANGES: tuple[str, ...] = ("add", "move", "remove", "weight", "no-fly")
"""The kinds of :func:`changed_map`."""


def changed_map(smap: SurveyMap, kind: str, seed: int, *, near: Sequence[Cell] = (), block: int = 2) -> SurveyMap:
    """``smap`` with one change of ``kind`` (one of :data:`SITE_CHANGES`).

    Args:
        smap: the map.
        kind: "add" (a target ``NEW`` on a free cell, weight 3 on a weighted map), "move" (a
            target to a free cell), "remove" (a target), "weight" (a target's weight to 5), or
            "no-fly" (a no-fly block).
        seed: seed of the draw.
        near: cells the no-fly block gets a corner on (e.g. the old loop's, so that it cuts
            the loop); () = anywhere free.
        block: the no-fly block's side, in cells.
    """
    if kind not in SITE_CHANGES:
        raise ValueError(f"kind={kind!r} not understood ({', '.join(SITE_CHANGES)}).")
    rng = np.random.default_rng([seed, SITE_CHANGES.index(kind)])
    g = smap.grid
    taken = set(smap.no_fly) | set(smap.target_cells) | {smap.start, smap.end}
    free = [(r, c) for r in range(g.rows) for c in range(g.cols) if (r, c) not in taken]
    weighted = any(t.weight != 1 for t in smap.targets)
    for _ in range(1000):
        data = copy.deepcopy(smap.to_dict())
        targets = data["targets"]
        i = int(rng.integers(len(targets)))
        if kind == "add":
            cell = free[int(rng.integers(len(free)))]
            targets.append({"name": "NEW", "cell": list(cell), **({"weight": 3.0} if weighted else {})})
        elif kind == "move":
            targets[i]["cell"] = list(free[int(rng.integers(len(free)))])
        elif kind == "remove":
            if len(targets) < 3:
                raise ValueError("a map of fewer than 3 targets keeps them all.")
            targets.pop(i)
        elif kind == "weight":
            targets[i]["weight"] = 5.0
        else:
            pool = [c for c in near if c not in taken] or free
            r0, c0 = pool[int(rng.integers(len(pool)))]
            cells = [(r0 + dr, c0 + dc) for dr in range(block) for dc in range(block)]
            data["no_fly"] = sorted({*map(tuple, data["no_fly"]), *(c for c in cells if g.contains(c) and
                                                                     c not in taken)})
            data["no_fly"] = [list(c) for c in data["no_fly"]]
        try:
            return SurveyMap.from_dict(data)
        except MapError:
            continue
    raise RuntimeError(f"no valid {kind} change found for seed {seed}")  # pragma: no cover
