"""The first-run note: one line on stderr when numba is about to compile the learner kernels."""

from __future__ import annotations

from collections.abc import Sequence

import click

from mavsurv.survey.survey_map import SurveyMap


def announce_compile(survey_map: SurveyMap, methods: Sequence[str], *, batch: bool = False) -> None:
    """Say on stderr, before planning ``methods`` on a route map, that numba will compile first.

    ``batch``: the methods run as batch trials (``reproduce``), else as ``plan`` runs them
    (in chunks, for the progress bar): the two compile different specialisations.

    Prints nothing when the kernels are in numba's cache (every run after the first),
    for tour and patrol maps (no numba kernel) and when numba's cache cannot be asked.
    """
    if survey_map.objective != "route":
        return
    from mavsurv.planning.learners.jit_cache import COMPILE_S_EACH, pending_compiles
    from mavsurv.planning.planner import default_params

    n_states = survey_map.grid.n_cells * (1 << survey_map.n_targets) * survey_map.horizon
    params = [default_params(m) for m in methods if m != "exact"]
    pending = pending_compiles(params, n_states, resumable=not batch)
    if pending:
        what = ("the exact solver's kernel" if not params else
                "the learner kernel" if pending == 1 else "the learner kernels")
        click.echo(f"compiling {what} (first run only, ~{pending * COMPILE_S_EACH} s)...", err=True)
