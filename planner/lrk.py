"""LRK: local re-planning around obstacle updates (sections 3.3 and 3.4 of the seed).

Conflict detection on the remaining trajectory (static updates, and moving
obstacles in space-time; :mod:`planner.conflict`) gives the collision
points CP1/CP2, the local start LS and the local goal LG.  The four methods
of the paper are tried in order, each reported by name: 1. local
kinodynamic planning (a local tree LS -> LG, then the rest of the plan
re-flown through its own points); 2. local tree path extraction (that
tree's branch nearest LG, continued towards the frontier local goal LG2
further on); 3. reactive kinodynamic planning (an evasive edge from the
current state, then a local tree from its end, the second local start SLS,
to LG); 4. reactive-local tree path extraction (that tree's branch, towards
LG2).  The local trees sample a box around the section with a share of
their samples near detour points beside the conflict.  Every new section is
spliced continuously in state and checked in space-time
(:mod:`planner.sections`); if all fail, the safe fallback manoeuvre.

Reaction-time rule: LS is the plan's sample ``reaction_time`` seconds
(default ``REACTION_TIME``) after the request time - the re-planning
budget plus a margin for sending the new section - and must come before
CP1; otherwise methods 1 and 2 do not apply.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from planner.conflict import LG_OFFSET, detour_points, find_conflict, local_goal
from planner.moving import MovingObstacle, swept_obstacles
from planner.problem import PlanningProblem
from planner.result import Trajectory
from planner.scenario import Obstacle
from planner.sections import SectionBuilder

REACTION_TIME = 5.0      # s from the request to LS
LG_RADIUS = 15.0         # m, local goal ball
SWEEP_MARGIN = 40.0      # s around the conflict over which moving obstacles are swept
LOCAL_MARGIN = 80.0      # m around the LS..LG section: the local tree's sampling box
LOCAL_SHARE = 0.6        # share of the budget for methods 1-2 (the rest: 3-4)

Outcome = Trajectory | str   # a plan, or why a method gave none


class ReplanStatus(StrEnum):
    """Outcome of a re-planning call."""

    STILL_VALID = "STILL_VALID"
    REPLANNED = "REPLANNED"
    NO_SAFE_REPLAN = "NO_SAFE_REPLAN"


@dataclass(frozen=True)
class ObstacleUpdate:
    """Static obstacles added or updated (by id), removed ids, and moving obstacles."""

    static: tuple[Obstacle, ...] = ()
    removed: tuple[str, ...] = ()
    moving: tuple[MovingObstacle, ...] = ()


@dataclass(frozen=True)
class ReplanResult:
    """The new plan (the old one for STILL_VALID), its version, and what was tried."""

    status: ReplanStatus
    trajectory: Trajectory
    version: int
    method: str | None = None
    tried: tuple[dict[str, Any], ...] = ()
    stats: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class _Conflict:
    """What the methods need to know of one conflict (sample indices into the plan)."""

    plan: Trajectory
    t_now: float
    cp1: int
    cp2: int
    lg: int
    static: list[Obstacle]
    moving: Sequence[MovingObstacle]
    hints: np.ndarray


def updated_obstacles(known: Sequence[Obstacle], update: ObstacleUpdate) -> list[Obstacle]:
    """Known static obstacles with the update's additions, replacements and removals."""
    replaced = {ob.id for ob in update.static} | set(update.removed)
    return [ob for ob in known if ob.id not in replaced] + list(update.static)


class Replanner:
    """Re-plans one problem's trajectory against obstacle updates.

    Parameters
    ----------
    budget : s of wall time for the methods (``LOCAL_SHARE`` of it for methods 1-2).
    reaction_time : s from the request to LS.
    local_iterations : iteration cap of each local tree.
    """

    def __init__(self, problem: PlanningProblem, budget: float = 1.0,
                 reaction_time: float = REACTION_TIME, local_iterations: int = 50_000) -> None:
        self.problem = problem
        self.budget = budget
        self.reaction_time = reaction_time
        self.sections = SectionBuilder(problem, local_iterations)

    def replan(self, plan: Trajectory, version: int, t_now: float,
               update: ObstacleUpdate) -> ReplanResult:
        """Check the remaining plan against ``update`` and repair it if needed."""
        started = time.perf_counter()
        static = updated_obstacles(self.problem.scenario.obstacles, update)
        checker = self.sections.checker(static)
        found = find_conflict(plan, t_now, checker, update.moving)
        sc = self.problem.scenario
        complete = np.linalg.norm(plan.states[-1, :3] - sc.goal_position) <= sc.goal_radius
        if found is None and complete:
            return ReplanResult(ReplanStatus.STILL_VALID, plan, version,
                                stats={"latency_ms": _ms(started)})
        if found is None:
            return self._resume(plan, version, t_now, static, update.moving, started)
        cp1, cp2 = found
        window = (float(plan.t[cp1]) - SWEEP_MARGIN, float(plan.t[cp2]) + SWEEP_MARGIN)
        lg = local_goal(plan, cp2, self.sections.checker(
            static + swept_obstacles(update.moving, *window)))
        conflict = _Conflict(plan, t_now, cp1, cp2, lg, static, update.moving,
                             detour_points(plan, cp1, cp2, checker, update.moving))
        ls = int(np.searchsorted(plan.t, t_now + self.reaction_time))
        stats: dict[str, Any] = {
            "cp1_t": float(plan.t[cp1]), "cp2_t": float(plan.t[cp2]),
            "time_to_conflict_s": round(float(plan.t[cp1]) - t_now, 2),
            "ls_t": float(plan.t[min(ls, len(plan.t) - 1)]), "lg_t": float(plan.t[lg]),
            "detour_points": len(conflict.hints)}
        tried = self._methods(conflict, ls, started)
        stats["latency_ms"] = _ms(started)
        for name, outcome in tried:
            if isinstance(outcome, Trajectory):
                return ReplanResult(ReplanStatus.REPLANNED, outcome, version + 1, name,
                                    _report(tried), stats)
        return ReplanResult(ReplanStatus.NO_SAFE_REPLAN,
                            self.sections.fallback(plan, t_now, cp1), version + 1,
                            "fallback_turn_away", _report(tried), stats)

    def _methods(self, c: _Conflict, ls: int, started: float) -> list[tuple[str, Outcome]]:
        """The four methods of section 3.3 in order, until one gives a plan."""
        sc = self.problem.scenario
        tried: list[tuple[str, Outcome]] = []
        local_deadline = started + LOCAL_SHARE * self.budget
        if ls >= c.cp1:
            reason = "conflict sooner than the reaction time"
            tried += [("local_kinodynamic_planning", reason),
                      ("local_tree_path_extraction", reason)]
        elif np.linalg.norm(c.plan.states[c.lg, :3] - sc.goal_position) <= (
                sc.goal_radius + LG_OFFSET):
            # near the end of the plan the local goal is the mission's goal itself
            tried.append(("local_kinodynamic_planning",
                          self._to_goal(c.plan, ls, c.static, c.moving, local_deadline,
                                        c.hints)))
        else:
            tried += self._local_methods(c, c.plan, ls, local_deadline,
                                         ("local_kinodynamic_planning",
                                          "local_tree_path_extraction"))
        if any(isinstance(outcome, Trajectory) for _, outcome in tried):
            return tried
        evasive = self.sections.evasive(c.plan, c.t_now, c.cp1, c.static, c.moving)
        if isinstance(evasive, str):
            return [*tried, ("reactive_kinodynamic_planning", evasive),
                    ("reactive_local_tree_path_extraction", evasive)]
        base, sls = evasive
        return tried + self._local_methods(c, base, sls, started + self.budget,
                                           ("reactive_kinodynamic_planning",
                                            "reactive_local_tree_path_extraction"))

    def _local_methods(self, c: _Conflict, base: Trajectory, ls: int, deadline: float,
                       names: tuple[str, str]) -> list[tuple[str, Outcome]]:
        """One local tree from ``base`` at ``ls`` towards LG; first its path to LG
        (``names[0]``), else the extraction of its branch nearest LG continued towards the
        frontier local goal LG2, ``LG_OFFSET`` m further (``names[1]``)."""
        sc, plan = self.problem.scenario, c.plan
        first = min(int(np.searchsorted(plan.t, base.t[ls])), c.lg)
        around = np.vstack([base.states[ls:ls + 1, :3], plan.states[first:c.lg + 1, :3]])
        bounds = (np.maximum(around.min(axis=0) - LOCAL_MARGIN, sc.bounds_min),
                  np.minimum(around.max(axis=0) + LOCAL_MARGIN, sc.bounds_max))
        tree = self.sections.tree(base, ls, plan.states[c.lg, :3].copy(), LG_RADIUS,
                                  float(plan.states[c.lg, 5]), bounds, c.static, c.moving,
                                  deadline, c.hints)
        outcomes: list[tuple[str, Outcome]] = []
        if tree.status.is_success and tree.trajectory is not None:
            outcome = self.sections.rejoin(base, ls, tree.trajectory, plan, c.lg, c.static,
                                           c.moving)
            outcomes.append((names[0], outcome))
            if isinstance(outcome, Trajectory):
                return outcomes
        else:
            outcomes.append((names[0], f"local tree did not reach LG ({tree.status.value})"))
        if tree.trajectory is None:
            outcomes.append((names[1], "the local tree has no branch to extract"))
            return outcomes
        lg2 = local_goal(plan, c.lg, self.sections.checker(c.static))
        outcomes.append((names[1], self.sections.rejoin(base, ls, tree.trajectory, plan, lg2,
                                                        c.static, c.moving)))
        return outcomes

    def _to_goal(self, plan: Trajectory, ls: int, static: list[Obstacle],
                 moving: Sequence[MovingObstacle], deadline: float,
                 hints: np.ndarray | None = None) -> Outcome:
        """Local kinodynamic planning from LS straight to the mission's goal ball (near the
        end of a plan, or for a plan that no longer reaches it after a fallback)."""
        sc = self.problem.scenario
        tree = self.sections.tree(plan, ls, sc.goal_position, sc.goal_radius, None,
                                  (sc.bounds_min, sc.bounds_max), static, moving, deadline,
                                  hints)
        if not tree.status.is_success or tree.trajectory is None:
            return f"local tree did not reach the goal ({tree.status.value})"
        return self.sections.splice(plan, ls, [tree.trajectory])

    def _resume(self, plan: Trajectory, version: int, t_now: float, static: list[Obstacle],
                moving: Sequence[MovingObstacle], started: float) -> ReplanResult:
        """The plan no longer reaches the goal (a fallback is being flown): plan from LS
        to the goal, or keep falling back."""
        ls = min(int(np.searchsorted(plan.t, t_now + self.reaction_time)), len(plan.t) - 2)
        outcome = self._to_goal(plan, ls, static, moving, started + self.budget)
        stats: dict[str, Any] = {"ls_t": float(plan.t[ls]), "resumed": True,
                                 "latency_ms": _ms(started)}
        if isinstance(outcome, Trajectory):
            return ReplanResult(ReplanStatus.REPLANNED, outcome, version + 1,
                                "local_kinodynamic_planning",
                                ({"method": "local_kinodynamic_planning",
                                  "outcome": "ok (LS to the goal)"},), stats)
        return ReplanResult(ReplanStatus.NO_SAFE_REPLAN,
                            self.sections.fallback(plan, t_now, len(plan.t) - 1), version + 1,
                            "fallback_turn_away",
                            ({"method": "local_kinodynamic_planning", "outcome": outcome},),
                            stats)


def _ms(started: float) -> float:
    return round(1e3 * (time.perf_counter() - started), 2)


def _report(tried: list[tuple[str, Outcome]]) -> tuple[dict[str, Any], ...]:
    return tuple({"method": name, "outcome": "ok" if isinstance(outcome, Trajectory)
                  else outcome} for name, outcome in tried)
