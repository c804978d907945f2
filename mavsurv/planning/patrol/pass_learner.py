"""The RL patrol planner at 9–200 targets: learned pass counts per weighted target (issue 18 item 3).

The prefix tree of :mod:`.patrol_learner` is too bushy beyond 8 targets, and a
single extra pass (``insert_passes``) rarely lowers the worst weighted lag of a
tour: every heavy target sits at ``w · T`` and one more pass of one of them only
lengthens the loop.  The loop has to be restructured as a whole: a heavy target
comes back every round, a light one once in several.

**Loop structure.**  One loop is ``R`` *rounds*.  Target ``i`` is passed in
``f_i`` of them, ``f_i`` a divisor of ``R``, evenly spaced: rounds ``o_i, o_i +
R/f_i, …`` (``o_i < R/f_i``, its *offset*).  Every round passes its targets in the
order of the default tour (LKH-3's); the loop is the rounds one after another.  The
model lag of ``i`` is then about ``R / f_i`` round lengths.

**Semi-MDP over pass counts and rounds.**  A trial is an episode of decisions:
the *shape* (``R`` from :data:`ROUNDS`, the rule of the default offsets, and the
scale ``s`` of the prior counts ``f ≈ s · R · w_i / w_max``), then per target its
pass count ``f_i`` (heaviest first), then per target its offset ``o_i``.  The
episode's cost is the ``p``-norm (:data:`SOFT_P`) of the weighted model lags of
the loop it builds (:mod:`.pass_kernel`), a smooth stand-in for their maximum that
sees every target near the worst.  Values are learned per decision, ``Q(shape)``,
``Q(shape, i, f)`` and ``Q(shape, i, f, o)``: the least cost of any trial that took
it (the Bellman backup of a deterministic problem, kept as a minimum).  The first
:data:`PRIOR_TRIALS` trials sweep every shape once with the prior counts and
default offsets (no learned value steers them: a sweep, labelled ``pass-sweep``
when it wins).  After that a trial takes the shape of least ``Q`` (another one at
random with probability ε, falling linearly from 0.3 to 0.05), each target's count
and offset of least ``Q`` (untried: the prior), then explores: one or two
targets near the worst weighted lag get a pass more, or ones with slack a pass
less, and one or two targets move to another round (seeded
``numpy.random.Generator``: same seed, same loop).  Greedy on these values rebuilds
the best loop found, so the learning acts like a stochastic local search over pass
counts and offsets steered by the values of the decisions; it is measured against
equal-time classical baselines in ``benchmarks/bench_patrol_passes.py``.

The best trial's loop is then polished by pass insertions and removals
(:func:`.pass_kernel.polish_passes`, a classical local search; the label says so
when it changed the value).  The result never claims more than it did: the
caller compares it with tour + ``insert_passes`` and flies whichever is better,
named by what produced it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from mavsurv.planning.patrol.pass_kernel import polish_passes, weighted_lags

FloatArray = npt.NDArray[np.float64]
ROUNDS: tuple[int, ...] = (2, 3, 4, 6, 8)
"""Rounds per loop the learner chooses among."""
PRIOR_SCALES: tuple[float, ...] = (0.75, 1.0, 1.5)
"""Pass-count priors ``f ≈ s · R · w_i / w_max`` the learner starts from."""
_SHAPES: tuple[tuple[int, bool, float], ...] = tuple((r, sp, s) for r in ROUNDS for sp in (True, False)
                                                     for s in PRIOR_SCALES)
PRIOR_TRIALS = len(_SHAPES)
"""The first trials: every (``R``, offsets, prior scale) once, from the prior counts (a sweep, not learning)."""
DEFAULT_TRIALS = 2000
"""Trial budget of the default plan (a count: same seed, same loop on any machine)."""
SOFT_P = 16.0
"""The trials' cost: the ``p``-norm of the weighted lags (``p = 16``), a smooth stand-in for their maximum."""
POLISH_MOVES = 400
"""Most insertion/removal moves of the final polish."""
POLISH_WORK = 4e9
"""Fewer moves on large loops: at most about this many sequence steps in all (``K · m²`` a move)."""
GAIN_RTOL = 1e-6
"""A seeded run's trial "finds a better loop" when it lowers the best value by more than this fraction."""

Shape = tuple[int, bool, float]
CountKey = tuple[int, bool, float, int, int]
OffsetKey = tuple[int, bool, float, int, int, int]


@dataclass(frozen=True, slots=True, kw_only=True)
class PassMemory:
    """What a run learned: its best trial's decisions and the decision values (kept for a re-plan, :mod:`.pass_seed`).

    Args:
        shape: ``(R, spread, scale)`` of the best trial; ``passes``, ``offsets``: its ``f_i``, ``o_i``.
        soft: the best trial's cost (the ``p``-norm of its weighted lags, s).
        learned: the best trial was steered by learned values (not the prior sweep's).
        q_r, q_f, q_o: the values ``Q(shape)``, ``Q(shape, i, f)``, ``Q(shape, i, f, o)`` (target indices).
    """

    shape: Shape
    passes: tuple[int, ...]
    offsets: tuple[int, ...]
    soft: float
    learned: bool
    q_r: dict[Shape, float] = field(repr=False)
    q_f: dict[CountKey, float] = field(repr=False)
    q_o: dict[OffsetKey, float] = field(repr=False)


@dataclass(frozen=True, slots=True, kw_only=True)
class PassStart:
    """A seeded start of :func:`learn_passes` (a warm re-plan; built by :func:`.pass_seed.seeded_start`).

    Trial 0 rebuilds the old best loop's decisions on the new map (``shape``, ``passes``, ``offsets``:
    by target of the new map, an added target with its prior); the old values (``memory``, re-keyed to
    the new targets) are then scaled by that trial's cost over ``memory.soft`` and steer the trials
    that follow, with ε falling from ``epsilon[0]`` to ``epsilon[1]``.  The run stops once ``patience``
    trials in a row found no better loop (``converged``), or at its budget.
    """

    shape: Shape
    passes: tuple[int, ...]
    offsets: tuple[int, ...]
    memory: PassMemory
    patience: int
    epsilon: tuple[float, float] = (0.1, 0.02)
    sweep: bool = True
    polish_top: int = 3
    margin: float = 0.05
    """The old values are scaled up by this fraction more: a decision is preferred once a trial on the new map
    confirms it (values only fall), never for a stale old value below every new trial."""
    """The final pass polish runs from the best loops of this many shapes (a cold run: from the best loop)."""
    """Trials 1 … :data:`PRIOR_TRIALS` sweep every shape once (counts: the seeded values, else the prior)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class PassLearnResult:
    """What the pass-count learner reached.

    Args:
        seq: the best visit sequence (cyclic, from target 0), after the polish.
        value: its worst weighted model lag (s).
        learned_value: the best trial's value before the polish.
        rounds: ``R`` of the best trial.
        passes: ``f_i`` of the best trial, per target.
        trials: trials run.
        best_trial: the index of the trial that built the best loop: below :data:`PRIOR_TRIALS` it is
            one of the prior sweep's (no learned value had steered it yet).
        values: decision values stored.
        capped: the wall-clock cap stopped it before its trial budget.
        learned: the best loop came from a trial steered by learned values, not from the prior sweep (a
            seeded run: nor from its sweep; its trial 0, the old best loop replayed, counts as learned when
            that loop was).
        converged: a seeded run stopped by its stability test (``patience`` trials without a better loop).
        memory: what the run learned (for the next re-plan).
    """

    seq: tuple[int, ...]
    value: float
    learned_value: float
    rounds: int
    passes: tuple[int, ...]
    trials: int
    best_trial: int
    values: int
    capped: bool
    learned: bool
    converged: bool = False
    memory: PassMemory | None = field(default=None, compare=False, repr=False)


def seq_value(seq: list[int] | tuple[int, ...], cost: FloatArray, weights: FloatArray) -> float:
    """Worst weighted model lag of a cyclic visit sequence (compiled :func:`.loop.sequence_lags`)."""
    return float(np.max(weighted_lags(np.asarray(seq, dtype=np.int64), cost, weights)))


def build_loop(tour: list[int], passes: list[int], rounds: int, spread: bool,
               offsets: list[int] | None = None) -> list[int]:
    """The visit sequence of ``R = rounds`` rounds with ``passes[i]`` passes of target ``i`` (module text).

    Args:
        tour: a tour over all targets: every round passes its targets in this order.
        passes: per target, a divisor of ``rounds``.
        rounds: ``R``.
        spread: the offsets of the targets at tour position ``q``: ``q mod (R / f)`` (True: neighbours
            alternate between rounds) or ``⌊q · (R / f) / K⌋`` (False: each round takes one arc of the tour).
        offsets: per target, its first round ``o_i < R / f_i``, instead of that rule.
    """
    k = len(tour)
    rnd: list[list[int]] = [[] for _ in range(rounds)]
    for q, i in enumerate(tour):
        step = rounds // passes[i]
        o = offsets[i] if offsets is not None else _rule(q, step, k, spread)
        for r in range(o, rounds, step):
            rnd[r].append(i)
    seq: list[int] = []
    for one in rnd:
        for i in one:
            if not seq or seq[-1] != i:
                seq.append(i)
    while len(seq) > 1 and seq[-1] == seq[0]:
        seq.pop()
    z = seq.index(0)
    return seq[z:] + seq[:z]


def _rule(q: int, step: int, k: int, spread: bool) -> int:
    """The default first round of the target at tour position ``q`` (:func:`build_loop`)."""
    return q % step if spread else q * step // k


def _divisors(r: int) -> list[int]:
    return [d for d in range(1, r + 1) if r % d == 0]


def learn_passes(cost: FloatArray, weights: FloatArray, tour: list[int], seed: int = 0, *,
                 trials: int = DEFAULT_TRIALS, time_limit_s: float = 60.0, learn: bool = True,
                 start: PassStart | None = None) -> PassLearnResult:
    """Learn pass counts per target by trials (module text) and polish the best loop.

    Args:
        cost: leg times ``c_ij`` (s), holds included.
        weights: target weights.
        tour: a tour over all targets (the backbone's order; e.g. LKH-3's).
        seed: seed of the exploration.
        trials: trial budget.
        time_limit_s: wall-clock cap (a capped run says so: ``capped``).
        learn: False = the same construction with uniformly random decisions and no values (the
            equal-time ablation of the benchmark, not learning).
        start: a seeded start (a re-plan, :class:`PassStart`); None = learn from nothing.
    """
    k = cost.shape[0]
    rng = np.random.default_rng(seed)
    order = sorted(range(k), key=lambda i: (-weights[i], i))
    w_max = float(weights.max())
    q_r: dict[Shape, float] = {}
    q_f: dict[CountKey, float] = {}
    q_o: dict[OffsetKey, float] = {}
    lags_of: dict[Shape, FloatArray] = {}
    best_val, best_seq, best_r, best_f, best_n = math.inf, list(tour), 1, [1] * k, -1
    best_shape, best_o, best_soft = _SHAPES[0], [0] * k, math.inf
    by_shape: dict[Shape, tuple[float, int, list[int]]] = {}  # per shape its best loop: value, trial, sequence
    first = 0 if start is None else 1  # a seeded run: trial 0 replays the old best loop, then values steer
    sweep = first + (len(_SHAPES) if start is None or start.sweep else 0)
    patience = math.inf if start is None else start.patience
    deadline = time.perf_counter() + time_limit_s
    n = gain_n = 0
    capped = converged = False
    while n < trials:
        if time.perf_counter() > deadline:
            capped = True
            break
        if n - gain_n >= patience:
            converged = True
            break
        if start is None:
            eps = 0.3 - 0.25 * n / max(1, trials - 1)
        else:
            eps = start.epsilon[0] - (start.epsilon[0] - start.epsilon[1]) * n / max(1, trials - 1)
        if start is not None and n == 0:
            shape, f, offs = start.shape, list(start.passes), list(start.offsets)
            seq = build_loop(tour, f, shape[0], shape[1], offs)
        else:
            shape, f, offs, seq = _trial(tour, weights, order, w_max, q_r, q_f, q_o, lags_of, rng, eps, n - first,
                                         learn, sweep - first)
        r = shape[0]
        lags = weighted_lags(np.asarray(seq, dtype=np.int64), cost, weights) / weights
        val = float(np.max(lags * weights))
        soft = val * float(np.sum((lags * weights / val) ** SOFT_P)) ** (1.0 / SOFT_P)
        n += 1
        if start is not None and n == 1:  # the old values, in the new map's units: scaled by the replay's cost
            rho = soft / start.memory.soft * (1.0 + start.margin)
            q_r = {key: v * rho for key, v in start.memory.q_r.items()}
            q_f = {key: v * rho for key, v in start.memory.q_f.items()}
            q_o = {key: v * rho for key, v in start.memory.q_o.items()}
        if learn:
            if soft < q_r.get(shape, math.inf) or shape not in lags_of:
                lags_of[shape] = lags * weights / val
            q_r[shape] = min(q_r.get(shape, math.inf), soft)
            for i in range(k):
                key = (*shape, i, f[i])
                q_f[key] = min(q_f.get(key, math.inf), soft)
                okey = (*shape, i, f[i], offs[i])
                q_o[okey] = min(q_o.get(okey, math.inf), soft)
        if val < by_shape.get(shape, (math.inf,))[0]:
            by_shape[shape] = (val, n - 1, seq)
        if val < best_val:
            if val < best_val * (1 - GAIN_RTOL):
                gain_n = n
            best_val, best_seq, best_r, best_f, best_n = val, seq, r, f, n - 1
            best_shape, best_o, best_soft = shape, offs, soft
    top = 1 if start is None else start.polish_top  # a seeded run polishes the best loops of its best shapes
    cands = [(best_val, best_n, best_seq), *sorted(v for v in by_shape.values() if v[1] != best_n)[:top - 1]]
    out, out_val, out_n = best_seq, best_val, best_n
    for _, c_n, c_seq in cands:
        moves = min(POLISH_MOVES, max(10, int(POLISH_WORK // (k * len(c_seq) ** 2))))  # a move costs K·m²
        pol = [int(x) for x in polish_passes(np.asarray(c_seq, dtype=np.int64), cost, weights, moves)]
        pol_val = seq_value(pol, cost, weights)
        if pol_val < out_val:
            z = pol.index(0)
            out, out_val, out_n = pol[z:] + pol[:z], pol_val, c_n
    learned = out_n >= sweep or (start is not None and out_n == 0 and start.memory.learned)
    memory = PassMemory(shape=best_shape, passes=tuple(best_f), offsets=tuple(best_o), soft=best_soft,
                        learned=learned, q_r=q_r, q_f=q_f, q_o=q_o)
    return PassLearnResult(seq=tuple(out), value=out_val, learned_value=best_val, rounds=best_r,
                           passes=tuple(best_f), trials=n, best_trial=out_n,
                           values=len(q_r) + len(q_f) + len(q_o), capped=capped, learned=learned,
                           converged=converged, memory=memory if learn else None)


def _trial(tour: list[int], weights: FloatArray, order: list[int], w_max: float, q_r: dict[Shape, float],
           q_f: dict[CountKey, float], q_o: dict[OffsetKey, float], lags_of: dict[Shape, FloatArray],
           rng: np.random.Generator, eps: float, n: int, learn: bool,
           sweep: int) -> tuple[Shape, list[int], list[int], list[int]]:
    """One trial's decisions (module text) and the loop they build: shape, counts, offsets, sequence."""
    k = len(tour)
    shape = _pick_shape(q_r, rng, eps, n, learn, sweep)
    r = shape[0]
    divs = _divisors(r)
    f = [1] * k
    for i in order:
        prior = min(divs, key=lambda d: (abs(d - shape[2] * r * weights[i] / w_max), -d))
        f[i] = _pick_count(q_f, shape, i, prior, divs, rng, learn)
    if learn and n >= sweep and shape in lags_of:  # explore around the shape's best loop
        lag = lags_of[shape]
        for _ in range(1 + int(rng.poisson(0.5 + 2 * eps))):
            if rng.random() < 0.5:
                continue  # this move goes to an offset (below)
            up = rng.random() < 0.5
            # a target near the worst weighted lag gets a pass more, one with slack a pass less
            cand = np.argsort(-lag if up else lag)[:max(1, int(rng.integers(1, 4)))]
            i = int(cand[int(rng.integers(len(cand)))])
            j = divs.index(f[i]) + (1 if up else -1)
            f[i] = divs[min(max(j, 0), len(divs) - 1)]
    offs = [0] * k
    for q, i in enumerate(tour):
        step = r // f[i]
        rule = _rule(q, step, k, shape[1])
        tried = {o: q_o[(*shape, i, f[i], o)] for o in range(step) if (*shape, i, f[i], o) in q_o}
        if not learn:
            offs[i] = int(rng.integers(step))
        else:
            offs[i] = min(tried, key=lambda o: (tried[o], o != rule)) if tried else rule
    if learn and n >= sweep:  # explore: one or two targets to another round
        movable = [i for i in range(k) if f[i] < r]
        for _ in range(int(rng.integers(1, 3)) if movable else 0):
            i = movable[int(rng.integers(len(movable)))]
            offs[i] = int(rng.integers(r // f[i]))
    return shape, f, offs, build_loop(tour, f, r, shape[1], offs)


def against_heuristic(cost: FloatArray, weights: FloatArray, tour: list[int], seed: int, time_limit_s: float | None,
                      heuristic: tuple[tuple[int, ...], float, str],
                      stats: dict[str, Any]) -> tuple[tuple[int, ...], str, PassMemory | None]:
    """The default above 8 targets: this learner against tour + insertion; the better loop and its label.

    Args:
        cost: leg times (s).
        weights: target weights.
        tour: the default tour (the rounds' order).
        seed: seed of the exploration.
        time_limit_s: None = :data:`DEFAULT_TRIALS` trials (60 s cap); a number = a wall-clock budget.
        heuristic: the tour + ``insert_passes`` loop, its model value and its label (the floor).
        stats: the plan's stats, updated with this learner's figures.

    Labels: ``learner`` when a trial steered by learned values built the loop, ``pass-sweep``
    when one of the prior sweep's trials did, ``+insertion`` when the final pass polish lowered
    it; the heuristic's own label when it is at least as good.  Also returns what the learner learned (kept in
    route.json for a re-plan, :mod:`.pass_seed`).
    """
    heur, heur_value, heur_label = heuristic
    res = learn_passes(cost, weights, tour, seed, trials=DEFAULT_TRIALS if time_limit_s is None else 10**9,
                       time_limit_s=60.0 if time_limit_s is None else time_limit_s)
    stats.update(insertion_value_s=round(heur_value, 6), pass_trials=res.trials, pass_best_trial=res.best_trial,
                 pass_rounds=res.rounds, pass_learned_value_s=round(res.learned_value, 6),
                 pass_value_s=round(res.value, 6), pass_capped=res.capped)
    if res.value >= heur_value * (1 - 1e-9):
        return heur, heur_label, res.memory
    polished = res.value < res.learned_value * (1 - 1e-9)
    return res.seq, ("learner" if res.learned else "pass-sweep") + ("+insertion" if polished else ""), res.memory


def _pick_shape(q_r: dict[Shape, float], rng: np.random.Generator, eps: float, n: int, learn: bool,
                sweep: int) -> Shape:
    if n < sweep or not learn:  # every shape once, from its prior; the ablation: always at random
        return _SHAPES[n if learn else int(rng.integers(len(_SHAPES)))]
    if rng.random() < eps:
        return _SHAPES[int(rng.integers(len(_SHAPES)))]
    return min(q_r, key=lambda sh: (q_r[sh], sh))


def _pick_count(q_f: dict[CountKey, float], shape: Shape, i: int,
                prior: int, divs: list[int], rng: np.random.Generator, learn: bool) -> int:
    if not learn:
        return divs[int(rng.integers(len(divs)))]
    tried = {d: q_f[(*shape, i, d)] for d in divs if (*shape, i, d) in q_f}
    return min(tried, key=lambda d: (tried[d], abs(d - prior))) if tried else prior
