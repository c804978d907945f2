"""Closed patrol loops over the targets: the ``tour`` and ``patrol`` objectives (issue 9).

One concept per module: :mod:`.graph` (legal-move graph, shortest paths),
:mod:`.loop` (visit sequences, cell loops, revisit intervals), :mod:`.learner`
(the RL tour learner), :mod:`.patrol_learner` and :mod:`.prefix` (the RL patrol
learner and its states), :mod:`.polish` (2-opt/Or-opt), :mod:`.heldkarp`,
:mod:`.ortools_tour`, :mod:`.exact_patrol` (baselines), :mod:`.bounds` (lower
bounds), :mod:`.loop_plot` (route.png) and :mod:`.plan` (the entry point).
"""

from __future__ import annotations

from mavsurv.planning.patrol.loop import LoopEvaluation, evaluate_loop
from mavsurv.planning.patrol.plan import LOOP_METHODS, LoopPlan, plan_loop

__all__ = ["LOOP_METHODS", "LoopEvaluation", "LoopPlan", "evaluate_loop", "plan_loop"]
