"""Whether a method's numba kernels still have to be compiled (the first-run note).

Numba compiles a kernel specialisation on its first call and caches it on disk
(``cache=True``: ``__pycache__`` beside the source, or ``NUMBA_CACHE_DIR``); a
fresh clone or a changed kernel source has an empty cache.  :func:`pending_compiles`
asks numba's cache index, before anything runs, which of the specialisations a
plan needs are missing, so the CLI can say "compiling ..." only when it will.

The argument types of a specialisation do not depend on the map's size, only on
whether the kernel reads dense tables, so they are taken from a prepared call
on a 3x3 map (:func:`mavsurv.planning.learners.run.kernel_call`).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache
from typing import Any

from mavsurv.planning.learners.params import LearnerParams
from mavsurv.planning.learners.run import DENSE_KERNEL_STATES, kernel_call
from mavsurv.planning.mdp import NUMPY_EXACT_STATES, PatrolMDP, RewardParams
from mavsurv.survey.survey_map import SurveyMap

#: Seconds one learner specialisation takes to compile on an idle 2-core x86_64
#: machine (benchmarks/bench_cold_start.py; docs/performance.md, "Cold start").
COMPILE_S_EACH = 2

#: A 3x3 map with one target: what the cache probe and the sweep workers' warm-up compile on.
TINY_MAP = """\
name: jit-cache-probe
origin: {lat_deg: 0.0, lon_deg: 0.0, alt_m: 0.0}
cell_size_m: 10
rows: 3
cols: 3
altitude_m: 10
start: [0, 0]
end: [0, 2]
targets:
  - {name: t, cell: [2, 1]}
horizon: 8
"""


@cache
def _tiny_mdp(invalid_move: str) -> PatrolMDP:
    smap = SurveyMap.from_yaml_text(TINY_MAP, path="<jit-cache-probe>")
    return PatrolMDP.from_map(smap, RewardParams(invalid_move=invalid_move))  # type: ignore[arg-type]


def _is_cached(dispatcher: Any, args: tuple[Any, ...]) -> bool | None:
    """Whether ``dispatcher`` has ``args``' specialisation in memory or in its disk cache.

    None when numba's cache cannot be asked (its internals are not public API).
    """
    try:
        sig = tuple(dispatcher.typeof_pyval(a) for a in args)
        if sig in dispatcher.overloads:
            return True
        disk = dispatcher._cache
        key = disk._index_key(sig, dispatcher.targetctx.codegen())
        return key in disk._cache_file._load_index()
    except Exception:  # a changed numba internal must never break planning
        return None


def _any_cached(dispatcher: Any) -> bool | None:
    """Whether ``dispatcher`` has any specialisation in memory or on disk.

    For the RTDP learner's chunk, whose argument types are the same on every map: any
    cached entry means it was compiled here before.  None when numba's cache cannot be asked.
    """
    try:
        return bool(dispatcher.overloads) or bool(dispatcher._cache._cache_file._load_index())
    except Exception:  # a changed numba internal must never break planning
        return None


def pending_compiles(params: Sequence[LearnerParams], n_states: int, *, resumable: bool = False) -> int:
    """How many numba specialisations planning ``params`` on a map of ``n_states`` will compile.

    ``resumable``: the chunked kernels that ``plan`` runs (else the one-call kernels of
    batch trials, as ``reproduce`` runs them).  Counts the learning kernels (one per
    distinct method structure) and, on maps
    beyond :data:`~mavsurv.planning.mdp.NUMPY_EXACT_STATES`, the exact solver's
    kernel.  Returns 0 when numba's cache cannot be asked.
    """
    dense = n_states <= DENSE_KERNEL_STATES
    seen: set[int] = set()
    pending = 0
    for p in params:
        if p.init == "relaxed":  # the RTDP learner: its own numba functions, not the kernel
            from mavsurv.planning.learners.rtdp import rtdp_chunk

            pending += _any_cached(rtdp_chunk) is False
            continue
        call = kernel_call(_tiny_mdp(p.invalid_move), p, 0, dense, resumable=resumable)
        if id(call.kernel) in seen:
            continue
        seen.add(id(call.kernel))
        pending += _is_cached(call.kernel, call.args) is False
    if n_states > NUMPY_EXACT_STATES:
        from mavsurv.planning.dp_kernel import backward_call

        tiny = _tiny_mdp("end")
        kernel, args = backward_call(tiny.move, tiny.target_bit, tiny.popcount, tiny.kernel_model, 1.0)
        pending += _is_cached(kernel, args) is False
    return pending
