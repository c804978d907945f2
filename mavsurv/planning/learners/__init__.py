"""Tabular learners of the patrol MDP: the paper's method, the scheduled
baseline and the improved planner, all one numba kernel (:mod:`.kernel`)."""

from __future__ import annotations

from mavsurv.planning.learners.params import (
    LearnerParams as LearnerParams,
    improved_params as improved_params,
    paper_params as paper_params,
    scheduled_params as scheduled_params,
)
from mavsurv.planning.learners.run import LearnOutcome as LearnOutcome, learn as learn
