"""What an RKP search gives: its progress reports, why it stopped, its figures and its
result (the planner's status values and outcome, :mod:`rksp.planner.rkp.planner`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from rksp.planner.core.outcome import PlanStatus
from rksp.planner.core.trajectory import PathFigures, Trajectory, Waypoints


@dataclass(frozen=True)
class RKPProgress:
    """How a tree is growing: ``iterations``, ``vertices``, the best vertex's distance to
    the goal (m) and the time since RKP started (s)."""

    iterations: int
    vertices: int
    best_distance_m: float
    elapsed_s: float


class StopReason(StrEnum):
    """Why the tree stopped growing."""

    GOAL_REACHED = "GOAL_REACHED"
    TIME_BUDGET = "TIME_BUDGET"
    ITERATION_CAP = "ITERATION_CAP"


@dataclass(frozen=True)
class RKPStats:
    """RKP's figures: tree size (the paper's offspring vertices), iterations, time (s),
    why it stopped, how near the goal it came (m), and the path's figures (if any)."""

    seed: int
    step_m: float
    vertices: int
    iterations: int
    planning_time_s: float
    termination: StopReason
    best_distance_to_goal_m: float
    path: PathFigures | None
    planner: str = "RKP"
    #: m, the length of the guide the samples were biased to (None: no guide)
    guide_m: float | None = None
    #: edges the run along the guide steered (0: no run), and whether it reached the goal
    run_steers: int = 0
    run_reached: bool = False


@dataclass(frozen=True)
class RKPResult:
    """The outcome of a tree search.  ``trajectory`` and ``waypoints`` are present for
    EXACT and APPROXIMATE; ``tree_edges`` holds the tree's branches (positions) for
    plots."""

    status: PlanStatus
    message: str
    trajectory: Trajectory | None
    waypoints: Waypoints | None
    stats: RKPStats
    tree_edges: tuple[np.ndarray, ...] = field(default=(), metadata={"json": False})
