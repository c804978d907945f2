"""What the pass-count learner learned, kept in ``route.json``, and a re-plan seeded from it (issue 18 item 5).

A cold ``patrol`` plan above 8 targets learns pass counts and rounds per target
(:mod:`.pass_learner`, 2,000 trials).  ``plan --out`` keeps what it learned in
the ``warm_start`` record (:func:`memory_record`, key ``pass_learner``, version
:data:`RECORD_VERSION`), by target **name**:

* ``shape`` (``rounds``, ``spread``, ``scale``), ``passes`` and ``offsets``: the best
  trial's decisions (its loop is rebuilt from them over any tour);
* ``soft_s``: that trial's cost (the ``p``-norm of its weighted lags), the unit of the values;
* ``values``: the decision values ``Q(shape)``, ``Q(shape, i, f)``, ``Q(shape, i, f, o)`` of
  the :data:`SAVED_SHAPES` best shapes (the others are re-learned if ever chosen).

:func:`read_record` checks it (a wrong type, an unknown shape, a pass count that does
not divide its rounds, an offset out of range, a value that is not a positive number:
``ValueError``, i.e. a damaged warm-start record; another version: not read, and
the re-plan learns its passes cold, saying so).  :func:`seeded_start` maps it onto the
new map's targets by name: a kept target keeps its count and offset (a changed weight
scales its count), an added one starts from the prior and the default offset, a
removed one is dropped.  The seeded run (:class:`.pass_learner.PassStart`) replays the
old best loop on the new map, scales the old values by that replay's cost, and runs at
most :data:`WARM_TRIALS` trials at ε 0.1 → 0.02, stopping once :data:`WARM_PATIENCE`
trials in a row found no better loop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from mavsurv.planning.patrol.pass_learner import (
    PRIOR_SCALES,
    ROUNDS,
    PassMemory,
    PassStart,
    _divisors,
    _rule,
)
from mavsurv.survey.survey_map import SurveyMap

FloatArray = npt.NDArray[np.float64]
RECORD_KEY = "pass_learner"
"""The key of the learner's record inside the ``warm_start`` record."""
RECORD_VERSION = 1
SAVED_SHAPES = 3
"""How many shapes' values are kept (the best by ``Q(shape)``)."""
WARM_TRIALS = 300
"""Trial budget of a seeded re-plan (the cold plan's: :data:`.pass_learner.DEFAULT_TRIALS`, 2,000)."""
WARM_PATIENCE = 40
WARM_POLISH_TOP = 3
"""The seeded run's final pass polish starts from the best loops of this many shapes."""
WARM_MARGIN = 0.05
"""The old values are scaled 5 % above the replay's cost (:attr:`.pass_learner.PassStart.margin`)."""
"""A seeded re-plan stops once this many trials in a row found no better loop (its stability test)."""


def memory_record(mem: PassMemory, names: Sequence[str]) -> dict[str, Any]:
    """The ``pass_learner`` record of a run's memory (floats in full: JSON round-trips them exactly)."""
    top = sorted(mem.q_r, key=lambda sh: (mem.q_r[sh], sh))[:SAVED_SHAPES]
    if mem.shape not in top:
        top = [mem.shape, *top[:SAVED_SHAPES - 1]]
    values = []
    for sh in top:
        counts: dict[str, list[list[float]]] = {}
        offsets: dict[str, list[list[float]]] = {}
        for (r, sp, sc, i, f), q in sorted(mem.q_f.items()):
            if (r, sp, sc) == sh:
                counts.setdefault(names[i], []).append([f, q])
        for (r, sp, sc, i, f, o), q in sorted(mem.q_o.items()):
            if (r, sp, sc) == sh:
                offsets.setdefault(names[i], []).append([f, o, q])
        values.append({"rounds": sh[0], "spread": sh[1], "scale": sh[2], "value": mem.q_r[sh], "counts": counts,
                       "offsets": offsets})
    return {"version": RECORD_VERSION, "shape": {"rounds": mem.shape[0], "spread": mem.shape[1],
                                                 "scale": mem.shape[2]},
            "passes": dict(zip(names, mem.passes, strict=True)), "offsets": dict(zip(names, mem.offsets, strict=True)),
            "soft_s": mem.soft, "learned": mem.learned, "values": values}


def read_record(raw: Any) -> tuple[dict[str, Any] | None, str]:
    """The checked record and "" (usable), or None and why not (another version); ValueError: damaged."""
    if not isinstance(raw, dict):
        raise ValueError("'pass_learner' is not a table")
    version = raw.get("version")
    if version != RECORD_VERSION:
        return None, (f"its pass-learner record is version {version!r}, this mavsurv reads version "
                      f"{RECORD_VERSION}")
    shape = _shape(raw.get("shape"))
    passes, offsets = raw.get("passes"), raw.get("offsets")
    if not isinstance(passes, dict) or not isinstance(offsets, dict) or set(passes) != set(offsets) or not passes:
        raise ValueError("'passes'/'offsets' are not tables over the same target names")
    for name, f in passes.items():
        o = offsets[name]
        if not _is_int(f) or f not in _divisors(shape[0]) or not _is_int(o) or not 0 <= o < shape[0] // f:
            raise ValueError(f"pass count {f!r} / offset {o!r} of {name!r} do not fit {shape[0]} rounds")
    soft = _positive(raw.get("soft_s"), "soft_s")
    if not isinstance(raw.get("learned"), bool) or not isinstance(raw.get("values"), list):
        raise ValueError("'learned' or 'values' not understood")
    values = []
    for v in raw["values"]:
        if not isinstance(v, dict) or not isinstance(v.get("counts"), dict) or not isinstance(v.get("offsets"), dict):
            raise ValueError("a 'values' entry is not a table with counts and offsets")
        sh = _shape(v)
        divs = _divisors(sh[0])
        counts = {str(n): [(_int_in(f, divs), _positive(q, "a count value")) for f, q in _pairs(rows, 2)]
                  for n, rows in v["counts"].items()}
        offs = {str(n): [_offset_row(row, sh[0]) for row in _pairs(rows, 3)] for n, rows in v["offsets"].items()}
        values.append({"shape": sh, "value": _positive(v.get("value"), "a shape value"), "counts": counts,
                       "offsets": offs})
    return {"shape": shape, "passes": {str(k): int(f) for k, f in passes.items()},
            "offsets": {str(k): int(o) for k, o in offsets.items()}, "soft": soft, "learned": raw["learned"],
            "values": values}, ""


def seeded_start(rec: dict[str, Any], smap: SurveyMap, old_map: SurveyMap, tour: Sequence[int]) -> PassStart:
    """The learner's start on ``smap`` from a :func:`read_record` record of ``old_map`` (names map the targets)."""
    names = [t.name for t in smap.targets]
    index = {n: i for i, n in enumerate(names)}
    old_w = {t.name: t.weight for t in old_map.targets}
    weights = np.array([t.weight for t in smap.targets])
    w_max = float(weights.max())
    r, spread, scale = rec["shape"]
    divs = _divisors(r)
    pos = {i: q for q, i in enumerate(tour)}
    passes, offsets = [], []
    for i, n in enumerate(names):
        if n in rec["passes"] and n in old_w:
            f = rec["passes"][n]
            if weights[i] != old_w[n]:  # a changed weight scales its count
                f = _nearest(divs, f * weights[i] / old_w[n])
            o = rec["offsets"][n] % (r // f)
        else:  # an added target: the prior count, the default offset
            f = _nearest(divs, scale * r * weights[i] / w_max)
            o = _rule(pos[i], r // f, len(names), spread)
        passes.append(f)
        offsets.append(o)
    q_r, q_f, q_o = {}, {}, {}
    for v in rec["values"]:
        sh = v["shape"]
        q_r[sh] = v["value"]
        for n, rows in v["counts"].items():
            if n in index:
                for f, q in rows:
                    q_f[(*sh, index[n], f)] = q
        for n, rows in v["offsets"].items():
            if n in index:
                for f, o, q in rows:
                    q_o[(*sh, index[n], f, o)] = q
    memory = PassMemory(shape=(r, spread, scale), passes=tuple(passes), offsets=tuple(offsets), soft=rec["soft"],
                        learned=rec["learned"], q_r=q_r, q_f=q_f, q_o=q_o)
    return PassStart(shape=(r, spread, scale), passes=tuple(passes), offsets=tuple(offsets), memory=memory,
                     patience=WARM_PATIENCE, polish_top=WARM_POLISH_TOP, margin=WARM_MARGIN)


def _nearest(divs: list[int], x: float) -> int:
    """The pass count nearest ``x`` (ties: the larger), as the learner's prior picks it."""
    return min(divs, key=lambda d: (abs(d - x), -d))


def _shape(raw: Any) -> tuple[int, bool, float]:
    if not isinstance(raw, dict):
        raise ValueError("a 'shape' is not a table")
    r, sp, sc = raw.get("rounds"), raw.get("spread"), raw.get("scale")
    if r not in ROUNDS or not _is_int(r) or not isinstance(sp, bool) or sc not in PRIOR_SCALES:
        raise ValueError(f"shape rounds={r!r} spread={sp!r} scale={sc!r} is not one the learner takes")
    return int(r), sp, float(sc)


def _is_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _int_in(x: Any, allowed: Sequence[int] | range) -> int:
    if not _is_int(x) or x not in allowed:
        raise ValueError(f"{x!r} is not one of the allowed pass counts/offsets")
    return int(x)


def _offset_row(row: list[Any], rounds: int) -> tuple[int, int, float]:
    f = _int_in(row[0], _divisors(rounds))
    return f, _int_in(row[1], range(rounds // f)), _positive(row[2], "an offset value")


def _positive(x: Any, what: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x <= 0:
        raise ValueError(f"{what} {x!r} is not a positive number")
    return float(x)


def _pairs(rows: Any, n: int) -> list[list[Any]]:
    if not isinstance(rows, list) or not all(isinstance(x, list) and len(x) == n for x in rows):
        raise ValueError(f"a values row is not a list of {n}-lists")
    return rows


def seeded_passes(cost: FloatArray, weights: FloatArray, rounds: list[int], old_seq: Sequence[int], warm: Any,
                  smap: SurveyMap, seed: int, stats: dict[str, Any]) -> tuple[tuple[int, ...], str]:
    """A warm patrol above 8 targets: the learner seeded from the old plan's, against the old loop re-polished.

    Args:
        cost: the new map's leg times (s).
        weights: its target weights.
        rounds: the tour the learner's rounds follow.
        old_seq: the old plan's visit sequence repaired on the new map (:func:`.warm.repaired_sequence`).
        warm: the :class:`.warm.WarmStart` (its ``pass_record`` is set).
        smap: the new map.
        seed: the exploration's seed.
        stats: the plan's stats, updated with the learner's figures and its memory (for the next re-plan).

    Returns the better loop and what produced it: ``learner(warm)`` (a trial of the seeded learner;
    ``pass-sweep(warm)`` when it is the old loop's replay and that loop came from the old run's prior
    sweep), ``+insertion`` when the final pass polish lowered it; ``warm-start+insertion`` when the old
    loop, repaired and polished by the same pass insertions and removals, is at least as good.
    """
    from mavsurv.planning.patrol.pass_kernel import polish_passes
    from mavsurv.planning.patrol.pass_learner import POLISH_MOVES, POLISH_WORK, learn_passes, seq_value
    from mavsurv.planning.patrol.plan import PASS_MEMORY_KEY

    k = cost.shape[0]
    start = seeded_start(warm.pass_record, smap, warm.old_map, rounds)
    res = learn_passes(cost, weights, rounds, seed, trials=WARM_TRIALS, start=start)
    floors: list[tuple[float, int, tuple[int, ...]]] = []
    for base in (old_seq, rounds):  # the old loop and the rounds' tour, each polished by pass insertions/removals
        arr = np.asarray(base, dtype=np.int64)
        moves = min(POLISH_MOVES, max(10, int(POLISH_WORK // (k * len(arr) ** 2))))
        pol = [int(x) for x in polish_passes(arr, cost, weights, moves)]
        z = pol.index(0)
        floors.append((seq_value(pol, cost, weights), len(floors), tuple(pol[z:] + pol[:z])))
    floor_value, which, floor = min(floors)
    stats[PASS_MEMORY_KEY] = res.memory
    stats.update(pass_learner="seeded", pass_trials=res.trials, pass_converged=res.converged,
                 pass_best_trial=res.best_trial, pass_rounds=res.rounds,
                 pass_learned_value_s=round(res.learned_value, 6), pass_value_s=round(res.value, 6),
                 pass_capped=res.capped, insertion_value_s=round(floor_value, 6))
    if res.value < floor_value * (1 - 1e-9):
        polished = res.value < res.learned_value * (1 - 1e-9)
        return res.seq, ("learner(warm)" if res.learned else "pass-sweep(warm)") + ("+insertion" if polished else "")
    if which == 1:
        return floor, "warm-start+polish+insertion"
    changed = floor_value < seq_value(list(old_seq), cost, weights) * (1 - 1e-9)
    return floor, "warm-start" + ("+insertion" if changed else "")
