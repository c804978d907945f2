"""Tabular learners of the patrol MDP: the paper's method, the scheduled
baseline and the improved planner, all one numba kernel (:mod:`.kernel`).
"""

from __future__ import annotations

from mavsurv.planning.learners.params import LearnerParams as LearnerParams
from mavsurv.planning.learners.params import improved_params as improved_params
from mavsurv.planning.learners.params import paper_params as paper_params
from mavsurv.planning.learners.params import scheduled_params as scheduled_params
from mavsurv.planning.learners.run import LearnOutcome as LearnOutcome
from mavsurv.planning.learners.run import learn as learn
