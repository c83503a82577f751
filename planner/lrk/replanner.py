"""LRK: local re-planning around obstacle updates (sections 3.3 and 3.4 of the seed).

Conflict detection on the remaining trajectory (static updates, and moving
obstacles in space-time; :mod:`rksp.planner.lrk.conflict`) gives the collision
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
(:mod:`rksp.planner.lrk.sections`); if all fail, the safe fallback manoeuvre.

Reaction-time rule: LS is the plan's sample ``reaction_time`` seconds
(default ``REACTION_TIME``) after the request time - the re-planning
budget plus a margin for sending the new section - and must come before
CP1; otherwise methods 1 and 2 do not apply.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from rksp.planner.core.moving import MovingObstacle, first_conflict, swept_obstacles
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.lrk.conflict import LG_OFFSET, detour_points, find_conflict, local_goal
from rksp.planner.lrk.section_refine import prepare, refine_section
from rksp.planner.lrk.sections import SectionBuilder
from rksp.planner.lrk.update import ObstacleUpdate, ReplanResult, ReplanStatus, updated_obstacles

REACTION_TIME = 5.0      # s from the request to LS
LG_RADIUS = 15.0         # m, local goal ball
SWEEP_MARGIN = 40.0      # s around the conflict over which moving obstacles are swept
LOCAL_MARGIN = 80.0      # m around the LS..LG section: the local tree's sampling box
LOCAL_SHARE = 0.6        # share of the budget for methods 1-2 (the rest: 3-4)
MAX_REPAIRS = 3          # conflicts repaired in one call, in order along the plan

Outcome = Trajectory | str   # a plan, or why a method gave none


@dataclass(frozen=True)
class _Call:
    """One re-planning call: when it started and must end (``time.perf_counter()`` s),
    and the figures it reports."""

    started: float
    deadline: float
    report: dict[str, Any]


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


class Replanner:
    """Re-plans one problem's trajectory against obstacle updates.

    Parameters
    ----------
    budget : s of wall time for the methods (``LOCAL_SHARE`` of it for methods 1-2).
    reaction_time : s from the request to LS.
    local_iterations : iteration cap of each local tree.
    refine : refine the new section by NPO when at least ``REFINE_MIN`` s of the budget
        are left (the solvers are then built here, once per process).
    """

    def __init__(self, problem: PlanningProblem, budget: float = 1.0,
                 reaction_time: float = REACTION_TIME, local_iterations: int = 50_000,
                 refine: bool = True) -> None:
        self.problem = problem
        self.budget = budget
        self.reaction_time = reaction_time
        self.refine = refine
        self.sections = SectionBuilder(problem, local_iterations)
        if refine:
            prepare(problem.vehicle)

    def replan(self, plan: Trajectory, version: int, t_now: float,
               update: ObstacleUpdate) -> ReplanResult:
        """Check the remaining plan against ``update`` and repair it if needed."""
        started = time.perf_counter()
        call = _Call(started, started + self.budget, {})
        static = updated_obstacles(self.problem.scenario.obstacles, update)
        checker = self.sections.checker(static)
        found = find_conflict(plan, t_now, checker, update.moving)
        sc = self.problem.scenario
        complete = np.linalg.norm(plan.states[-1, :3] - sc.goal_position) <= sc.goal_radius
        if found is None and complete:
            return ReplanResult(ReplanStatus.STILL_VALID, plan, version,
                                stats={"latency_ms": _ms(started)})
        if found is None:
            return self._resume(plan, version, t_now, static, update.moving, call)
        current, method = plan, None
        tried: list[tuple[str, Outcome]] = []
        stats: dict[str, Any] = {}
        remaining: tuple[int, int] | None = found
        # conflicts are repaired in order along the plan, each on the previous repair
        for _ in range(MAX_REPAIRS):
            if remaining is None:
                break
            repaired, attempts, figures = self._repair(current, t_now, remaining, static,
                                                       update, call)
            tried += attempts
            stats = stats or figures
            if repaired is None:
                break
            method = method or repaired[0]
            current = repaired[1]
            remaining = find_conflict(current, t_now, checker, update.moving)
        stats.update(call.report, latency_ms=_ms(started))
        if method is None:
            return ReplanResult(ReplanStatus.NO_SAFE_REPLAN,
                                self.sections.fallback(plan, t_now, found[0]), version + 1,
                                "fallback_turn_away", _report(tried), stats)
        if remaining is not None:
            stats["remaining_conflict"] = {
                "cp1_t": float(current.t[remaining[0]]),
                "time_to_conflict_s": round(float(current.t[remaining[0]]) - t_now, 2)}
        return ReplanResult(ReplanStatus.REPLANNED, current, version + 1, method,
                            _report(tried), stats)

    def _repair(self, plan: Trajectory, t_now: float, found: tuple[int, int],
                static: list[Obstacle], update: ObstacleUpdate, call: _Call
                ) -> tuple[tuple[str, Trajectory] | None, list[tuple[str, Outcome]],
                           dict[str, Any]]:
        """Repair the conflict ``found`` (CP1, CP2) of ``plan``: (the first method that
        gave a plan and the plan, or None), what was tried, and the conflict's figures."""
        cp1, cp2 = found
        window = (float(plan.t[cp1]) - SWEEP_MARGIN, float(plan.t[cp2]) + SWEEP_MARGIN)
        lg = local_goal(plan, cp2, self.sections.checker(
            static + swept_obstacles(update.moving, *window)))
        conflict = _Conflict(plan, t_now, cp1, cp2, lg, static, update.moving,
                             detour_points(plan, cp1, cp2, self.sections.checker(static),
                                           update.moving))
        ls = int(np.searchsorted(plan.t, t_now + self.reaction_time))
        figures: dict[str, Any] = {
            "cp1_t": float(plan.t[cp1]), "cp2_t": float(plan.t[cp2]),
            "time_to_conflict_s": round(float(plan.t[cp1]) - t_now, 2),
            "ls_t": float(plan.t[min(ls, len(plan.t) - 1)]), "lg_t": float(plan.t[lg]),
            "detour_points": len(conflict.hints)}
        tried = self._methods(conflict, ls, call)
        for name, outcome in tried:
            if isinstance(outcome, Trajectory):
                return (name, outcome), tried, figures
        return None, tried, figures

    def _methods(self, c: _Conflict, ls: int, call: _Call) -> list[tuple[str, Outcome]]:
        """The four methods of section 3.3 in order, until one gives a plan."""
        sc = self.problem.scenario
        tried: list[tuple[str, Outcome]] = []
        local_deadline = call.started + LOCAL_SHARE * self.budget
        if ls >= c.cp1:
            reason = "conflict sooner than the reaction time"
            tried += [("local_kinodynamic_planning", reason),
                      ("local_tree_path_extraction", reason)]
        elif np.linalg.norm(c.plan.states[c.lg, :3] - sc.goal_position) <= (
                sc.goal_radius + LG_OFFSET):
            # near the end of the plan the local goal is the mission's goal itself
            tried.append(("local_kinodynamic_planning",
                          self._to_goal(c.plan, ls, c.static, c.moving, local_deadline,
                                        call, c.hints)))
        else:
            tried += self._local_methods(c, c.plan, ls, local_deadline, call,
                                         ("local_kinodynamic_planning",
                                          "local_tree_path_extraction"))
        if any(isinstance(outcome, Trajectory) for _, outcome in tried):
            return tried
        evasive = self.sections.evasive(c.plan, c.t_now, c.cp1, c.static, c.moving)
        if isinstance(evasive, str):
            return [*tried, ("reactive_kinodynamic_planning", evasive),
                    ("reactive_local_tree_path_extraction", evasive)]
        base, sls = evasive
        return tried + self._local_methods(c, base, sls, call.deadline, call,
                                           ("reactive_kinodynamic_planning",
                                            "reactive_local_tree_path_extraction"))

    def _local_methods(self, c: _Conflict, base: Trajectory, ls: int, deadline: float,
                       call: _Call, names: tuple[str, str]) -> list[tuple[str, Outcome]]:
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
            outcome = self._finish(tree.trajectory, float(base.t[ls]), call,
                                   lambda section: self.sections.rejoin(
                                       base, ls, section, plan, c.lg, c.static, c.moving),
                                   c.static, c.moving)
            outcomes.append((names[0], outcome))
            if isinstance(outcome, Trajectory):
                return outcomes
        else:
            outcomes.append((names[0], f"local tree did not reach LG ({tree.status.value})"))
        if tree.trajectory is None:
            outcomes.append((names[1], "the local tree has no branch to extract"))
            return outcomes
        lg2 = local_goal(plan, c.lg, self.sections.checker(c.static))
        outcomes.append((names[1], self._finish(
            tree.trajectory, float(base.t[ls]), call, lambda section: self.sections.rejoin(
                base, ls, section, plan, lg2, c.static, c.moving), c.static, c.moving)))
        return outcomes

    def _finish(self, section: Trajectory, t0: float, call: _Call,
                join: Callable[[Trajectory], Outcome], static: list[Obstacle],
                moving: Sequence[MovingObstacle], goal: np.ndarray | None = None,
                goal_radius: float = 0.0) -> Outcome:
        """The plan ``join`` makes with ``section`` (starting at ``t0`` s); when it is one
        and the budget allows, the plan with the section refined by NPO instead, if that
        one also joins (checked in space-time: the OCP keeps clear of the moving
        obstacles at its nodes only).
        Reports ``plan_ms`` and the new section's time span ``section_t``."""
        plain = join(section)
        if isinstance(plain, str):
            return plain
        call.report["plan_ms"] = _ms(call.started)
        call.report["section_t"] = [round(t0, 3), round(t0 + section.duration, 3)]
        if not self.refine:
            return plain
        refined, figures = refine_section(self.problem, section, static, goal, goal_radius,
                                          call.deadline, moving, t0)
        call.report["refinement"] = figures
        if refined is None:
            return plain
        better = join(refined)
        if isinstance(better, str):
            figures.update(accepted=False, reason=f"refined section: {better}")
            return plain
        call.report["section_t"] = [round(t0, 3), round(t0 + refined.duration, 3)]
        return better

    def _to_goal(self, plan: Trajectory, ls: int, static: list[Obstacle],
                 moving: Sequence[MovingObstacle], deadline: float, call: _Call,
                 hints: np.ndarray | None = None) -> Outcome:
        """Local kinodynamic planning from LS straight to the mission's goal ball (near the
        end of a plan, or for a plan that no longer reaches it after a fallback)."""
        sc = self.problem.scenario
        tree = self.sections.tree(plan, ls, sc.goal_position, sc.goal_radius, None,
                                  (sc.bounds_min, sc.bounds_max), static, moving, deadline,
                                  hints)
        if not tree.status.is_success or tree.trajectory is None:
            return f"local tree did not reach the goal ({tree.status.value})"
        return self._finish(tree.trajectory, float(plan.t[ls]), call,
                            lambda section: self._joined_at_goal(plan, ls, section, moving),
                            static, moving, sc.goal_position, sc.goal_radius)

    def _joined_at_goal(self, plan: Trajectory, ls: int, section: Trajectory,
                        moving: Sequence[MovingObstacle]) -> Outcome:
        new = self.sections.splice(plan, ls, [section])
        if first_conflict(new.t[ls:], new.states[ls:, :3], moving,
                          self.problem.scenario.clearance):
            return "the spliced plan meets a moving obstacle"
        return new

    def _resume(self, plan: Trajectory, version: int, t_now: float, static: list[Obstacle],
                moving: Sequence[MovingObstacle], call: _Call) -> ReplanResult:
        """The plan no longer reaches the goal (a fallback is being flown): plan from LS
        to the goal, or keep falling back."""
        ls = min(int(np.searchsorted(plan.t, t_now + self.reaction_time)), len(plan.t) - 2)
        outcome = self._to_goal(plan, ls, static, moving, call.deadline, call)
        stats: dict[str, Any] = {"ls_t": float(plan.t[ls]), "resumed": True, **call.report,
                                 "latency_ms": _ms(call.started)}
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
