"""What the mission loop needs from a planner, and the in-process implementation.

The loop only ever talks to a :class:`PlannerInterface`, so the same mission
can be flown against the library in this process (:class:`InProcessPlanner`)
or against a planner service over HTTP.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from rksp.planner.core.deadline import Deadline
from rksp.planner.core.outcome import Rejection
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.lrk.replanner import Replanner
from rksp.planner.lrk.update import ObstacleUpdate, ReplanResult
from rksp.planner.pipeline import plan
from rksp.planner.rkp.planner import RKPSettings


@dataclass(frozen=True)
class InitialPlan:
    """The plan a mission starts on: its trajectory and version, and the figures the
    mission reports of it (tree size, the paper's offspring vertices; length in m)."""

    trajectory: Trajectory
    version: int
    offspring_vertices: int
    path_length_m: float


class PlannerInterface(Protocol):
    """A planner as the mission loop sees it (in-process or over HTTP)."""

    def plan(self, seed: int) -> InitialPlan | Rejection:
        """An initial plan, or why there is none."""

    def replan(self, trajectory: Trajectory, version: int, t_now: float,
               update: ObstacleUpdate) -> ReplanResult:
        """A repaired plan for an obstacle update."""


class InProcessPlanner:
    """:class:`PlannerInterface` over the library: RKP + NPO within ``plan_budget`` s,
    then LRK within ``replan_budget`` s per call."""

    def __init__(self, problem: PlanningProblem, replan_budget: float = 2.0,
                 refine: bool = True, plan_budget: float = 30.0) -> None:
        self.problem = problem
        self.refine = refine
        self.plan_budget = plan_budget
        # the service refines re-planned sections only for plans asked with refinement
        self.replanner = Replanner(problem, replan_budget, refine=refine)

    def plan(self, seed: int) -> InitialPlan | Rejection:
        result = plan(self.problem, RKPSettings(seed=seed), Deadline.after(self.plan_budget),
                      refine=self.refine)
        if result.trajectory is None or not result.status.is_success:
            return Rejection(result.message, result.status)
        return InitialPlan(result.trajectory, 1, result.stats.rkp.vertices,
                           round(result.trajectory.length, 3))

    def replan(self, trajectory: Trajectory, version: int, t_now: float,
               update: ObstacleUpdate) -> ReplanResult:
        return self.replanner.replan(trajectory, version, t_now, update)
