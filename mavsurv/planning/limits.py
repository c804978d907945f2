"""How large a route map the planner takes: its per-state memory and the refusal that
names the field at fault, raised before anything is allocated.
"""

from __future__ import annotations

import math

from mavsurv.errors import MapError
from mavsurv.survey.survey_map import SurveyMap

#: Bytes a state costs the route planner at its peak: the learner's value table and its
#: per-batch stamps, the exact solver's value table, and the learning rate or visit
#: counts of the paper's method (8 bytes each; the model itself is per cell, not per state).
BYTES_PER_STATE = 32
#: Memory the route planner's per-state tables may take.
MAX_TABLE_BYTES = 800_000_000
#: Largest state space the route planner builds (25 M states).
MAX_STATES = MAX_TABLE_BYTES // BYTES_PER_STATE
#: Largest state space whose dense (n_states, 8) arrays are built on request.
#: Largest state space whose dense (n_states, 8) arrays are built on request.
MAX_DENSE_STATES = 2_000_000


def check_size(survey_map: SurveyMap) -> None:
    """Refuse a map whose route state space would not fit :data:`MAX_TABLE_BYTES`.

    Raised before anything is allocated, as a :class:`MapError` naming the map file
    and the field (rows, cols, targets or horizon) that makes it too large: the one
    furthest above the largest value that would fit with the others unchanged.
    """
    g = survey_map.grid
    n_t, horizon = survey_map.n_targets, survey_map.horizon
    n_states = g.n_cells * (1 << n_t) * horizon
    if n_states <= MAX_STATES:
        return
    other = {
        "rows": g.cols * (1 << n_t) * horizon,
        "cols": g.rows * (1 << n_t) * horizon,
        "targets": g.n_cells * horizon,
        "horizon": g.n_cells * (1 << n_t),
    }
    fits: dict[str, int] = {}
    excess: dict[str, float] = {}
    for name, rest in other.items():
        room = MAX_STATES // rest
        if name == "targets":
            fits[name] = room.bit_length() - 1 if room >= 1 else -1
            excess[name] = float(n_t - fits[name])  # in factors of two
        else:
            fits[name] = room
            now = {"rows": g.rows, "cols": g.cols, "horizon": horizon}[name]
            excess[name] = math.log2(now / room) if room >= 1 else math.inf
    usable = [k for k in fits if fits[k] >= 1] or list(fits)
    field = max(usable, key=lambda k: excess[k])
    need_gb = n_states * BYTES_PER_STATE / 1e9
    fix = (f"at most {fits[field]} {field} would fit" if fits[field] >= 1 else
           f"no value of {field} alone fits")
    raise MapError(
        field,
        f"the route planner's tables would hold {n_states:,} states ({g.rows}x{g.cols} cells x 2^{n_t} "
        f"target masks x horizon {horizon}) and need ~{need_gb:,.1f} GB, over its limit of {MAX_STATES:,} "
        f"states ({MAX_TABLE_BYTES / 1e9:.1f} GB); {fix}",
        survey_map.source,
    )
