"""Planning: the paper's MDP, its learners, the planner behind ``mavsurv plan``, routes,
smoothing, Nelder-Mead tuning and the Table II reproduction.

Names are re-exported lazily, so ``from mavsurv.planning import plan`` reads naturally
while importing :mod:`mavsurv.planning.route` alone does not load numba.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from mavsurv.planning.convergence import LearnHistory as LearnHistory
    from mavsurv.planning.env import PatrolEnv as PatrolEnv
    from mavsurv.planning.learners import LearnerParams as LearnerParams
    from mavsurv.planning.learners import learn as learn
    from mavsurv.planning.mdp import PatrolMDP as PatrolMDP
    from mavsurv.planning.mdp import RewardParams as RewardParams
    from mavsurv.planning.mdp import optimum as optimum
    from mavsurv.planning.patrol import LoopEvaluation as LoopEvaluation
    from mavsurv.planning.patrol import LoopPlan as LoopPlan
    from mavsurv.planning.patrol import evaluate_loop as evaluate_loop
    from mavsurv.planning.patrol import plan_loop as plan_loop
    from mavsurv.planning.planner import METHODS as METHODS
    from mavsurv.planning.planner import PlanResult as PlanResult
    from mavsurv.planning.planner import plan as plan
    from mavsurv.planning.reproduce import ReproduceResult as ReproduceResult
    from mavsurv.planning.reproduce import reproduce as reproduce
    from mavsurv.planning.route import Route as Route
    from mavsurv.planning.tune import TuneResult as TuneResult
    from mavsurv.planning.tune import tune as tune

_EXPORTS = {
    "LearnHistory": "convergence",
    "PatrolEnv": "env",
    "LearnerParams": "learners",
    "learn": "learners",
    "PatrolMDP": "mdp",
    "RewardParams": "mdp",
    "optimum": "mdp",
    "LoopEvaluation": "patrol",
    "LoopPlan": "patrol",
    "evaluate_loop": "patrol",
    "plan_loop": "patrol",
    "METHODS": "planner",
    "PlanResult": "planner",
    "plan": "planner",
    "ReproduceResult": "reproduce",
    "reproduce": "reproduce",
    "Route": "route",
    "TuneResult": "tune",
    "tune": "tune",
}

__all__ = [
    "METHODS",
    "LearnHistory",
    "LearnerParams",
    "LoopEvaluation",
    "LoopPlan",
    "PatrolEnv",
    "PatrolMDP",
    "PlanResult",
    "ReproduceResult",
    "RewardParams",
    "Route",
    "TuneResult",
    "evaluate_loop",
    "learn",
    "optimum",
    "plan",
    "plan_loop",
    "reproduce",
    "tune",
]


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
