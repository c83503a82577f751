"""LRK (first part): local re-planning around obstacle updates (section 3.3/3.4).

Implemented so far: conflict detection on the remaining trajectory (static
updates, and moving obstacles in space-time), the collision points CP1/CP2,
the local start LS and local goal LG, method 1 (local kinodynamic planning
LS -> LG, then the rest of the plan re-flown through its own points), the
state-continuous splice, and the safe fallback manoeuvre.  Methods 2-4 of
the paper are not implemented yet; the result lists the methods tried.

Reaction-time rule: LS is the plan's sample ``REACTION_TIME`` seconds after
the request time (the re-planning budget plus a margin for sending the new
section), and must come before CP1; otherwise method 1 does not apply.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from dynamics.simulator import NX, ClosedLoopSimulator
from dynamics.state import PSI
from planner.follow import WaypointFollower
from planner.moving import MovingObstacle, first_conflict, swept_obstacles
from planner.problem import PlanningProblem
from planner.result import Trajectory
from planner.rkp import RKPlanner, RKPSettings
from planner.scenario import Obstacle
from planner.validity import ValidityChecker

REACTION_TIME = 5.0      # s from the request to LS
LG_OFFSET = 40.0         # m along the plan beyond CP2
LG_RADIUS = 15.0         # m, local goal ball
REJOIN_SPACING = 40.0    # m between the old plan's points re-flown after LG
FALLBACK_SPEED = 0.5     # m/s, slow steerage speed of the fallback manoeuvre
FALLBACK_TIME = 60.0     # s of fallback manoeuvre returned
SWEEP_MARGIN = 40.0      # s around the conflict over which moving obstacles are swept
LOCAL_MARGIN = 150.0     # m around the LS..LG section: the local tree's sampling box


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


def updated_obstacles(known: Sequence[Obstacle], update: ObstacleUpdate) -> list[Obstacle]:
    """Known static obstacles with the update's additions, replacements and removals."""
    replaced = {ob.id for ob in update.static} | set(update.removed)
    return [ob for ob in known if ob.id not in replaced] + list(update.static)


class Replanner:
    """Re-plans one problem's trajectory against obstacle updates."""

    def __init__(self, problem: PlanningProblem, budget: float = 1.0) -> None:
        self.problem = problem
        self.budget = budget
        self.sim = ClosedLoopSimulator(problem.vehicle)
        self.los = ClosedLoopSimulator(problem.vehicle, guidance="los")

    def _checker(self, obstacles: Sequence[Obstacle]) -> ValidityChecker:
        sc = self.problem.scenario
        return ValidityChecker(obstacles, sc.clearance, sc.bounds_min, sc.bounds_max)

    def conflict(self, plan: Trajectory, t_now: float, update: ObstacleUpdate,
                 checker: ValidityChecker) -> tuple[int, int] | None:
        """(CP1, CP2) sample indices of the first conflict after ``t_now``, or None."""
        start = int(np.searchsorted(plan.t, t_now))
        positions = plan.states[start:, :3]
        hits = []
        prefix = checker.valid_prefix(positions)
        if prefix < len(positions):
            # CP1: first invalid sample; CP2: last invalid one before 5 s of valid samples
            first, last, clear_run = prefix, prefix, 0
            for i in range(max(prefix - 1, 0), len(positions)):
                if checker.point_valid(positions[i]):
                    clear_run += 1
                    if clear_run >= 50 and last >= first:
                        break
                else:
                    if clear_run or i == max(prefix - 1, 0):
                        first = min(first, i)
                    last, clear_run = i, 0
            hits.append((first, last))
        moving = first_conflict(plan.t[start:], positions, update.moving,
                                self.problem.scenario.clearance)
        if moving is not None:
            hits.append((moving.first, moving.last))
        if not hits:
            return None
        first = min(h[0] for h in hits)
        last = max(h[1] for h in hits if h[0] == first)
        return start + first, start + last

    def _local_goal(self, plan: Trajectory, cp2: int, checker: ValidityChecker) -> int:
        """LG: the first sample ``LG_OFFSET`` m past CP2 (along the plan) that is valid
        for ``checker`` (static obstacles and swept moving ones), else the plan's end."""
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(plan.states[:, :3],
                                                                      axis=0), axis=1))])
        for i in np.nonzero(arc >= arc[cp2] + LG_OFFSET)[0][::10]:
            if checker.point_valid(plan.states[i, :3]):
                return int(i)
        return len(plan.t) - 1

    def _root(self, plan: Trajectory, index: int) -> np.ndarray:
        s = self.sim.initial_state(plan.states[index])
        s[NX:NX + 3] = plan.controls[index]
        return s

    def _local_tree(self, plan: Trajectory, ls: int, goal: np.ndarray, radius: float,
                    heading: float | None, bounds: tuple[np.ndarray, np.ndarray],
                    static: list[Obstacle], update: ObstacleUpdate,
                    deadline: float) -> Trajectory | str:
        """A local kinodynamic tree from the plan's state at LS to a goal ball (with a
        heading, if given); its edges are checked against moving obstacles in space-time."""
        sc = self.problem.scenario
        low, high = bounds
        scenario = dataclasses.replace(sc, obstacles=tuple(static), goal_position=goal,
                                       goal_radius=radius, bounds_min=low, bounds_max=high)
        checker = ValidityChecker(static, sc.clearance, low, high)
        local = PlanningProblem(scenario, self.problem.vehicle, plan.states[ls].copy(), checker)
        budget = max(deadline - time.perf_counter(), 0.05)
        result = RKPlanner(local, RKPSettings(time_budget=budget), self.sim,
                           root=self._root(plan, ls), goal_heading=heading,
                           t_root=float(plan.t[ls]), moving=update.moving).solve()
        if not result.status.is_success or result.trajectory is None:
            return f"local tree did not reach its goal ({result.status.value})"
        return result.trajectory

    def _splice(self, plan: Trajectory, ls: int, pieces: list[tuple[np.ndarray, np.ndarray]]
                ) -> Trajectory:
        """``plan`` up to LS, then ``(states, controls)`` pieces that continue it."""
        states = np.vstack([plan.states[:ls + 1]] + [s[1:] for s, _ in pieces])
        controls = np.vstack([plan.controls[:ls]] + [c for _, c in pieces]
                             + [pieces[-1][1][-1:]])
        t = np.concatenate([plan.t[:ls + 1],
                            plan.t[ls] + self.sim.dt * np.arange(1, len(states) - ls)])
        return Trajectory(t, states, controls)

    def _to_goal(self, plan: Trajectory, ls: int, static: list[Obstacle],
                 update: ObstacleUpdate, deadline: float) -> Trajectory | str:
        """Local kinodynamic planning from LS straight to the mission's goal ball (for a
        plan that no longer reaches it, e.g. after a fallback manoeuvre)."""
        sc = self.problem.scenario
        section = self._local_tree(plan, ls, sc.goal_position, sc.goal_radius, None,
                                   (sc.bounds_min, sc.bounds_max), static, update, deadline)
        if isinstance(section, str):
            return section
        return self._splice(plan, ls, [(section.states, section.controls[:-1])])

    def _method1(self, plan: Trajectory, ls: int, lg: int, static: list[Obstacle],
                 update: ObstacleUpdate, deadline: float) -> Trajectory | str:
        """Local kinodynamic planning LS -> LG, then the rest re-flown; or why not.
        The spliced plan is checked in space-time again."""
        sc = self.problem.scenario
        around = plan.states[ls:lg + 1, :3]
        bounds = (np.maximum(around.min(axis=0) - LOCAL_MARGIN, sc.bounds_min),
                  np.minimum(around.max(axis=0) + LOCAL_MARGIN, sc.bounds_max))
        section = self._local_tree(plan, ls, plan.states[lg, :3].copy(), LG_RADIUS,
                                   float(plan.states[lg, PSI]), bounds, static, update,
                                   deadline)
        if isinstance(section, str):
            return section.replace("its goal", "LG")
        # the rest is checked against static obstacles here, in space-time below
        follower = WaypointFollower(self.los, self._checker(static), sc.goal_position,
                                    sc.goal_radius)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(plan.states[lg:, :3],
                                                                      axis=0), axis=1))])
        marks = np.searchsorted(arc, np.arange(REJOIN_SPACING, arc[-1], REJOIN_SPACING))
        rejoin = plan.states[lg + marks, :3] if len(marks) else np.zeros((0, 3))
        end_state = self.sim.initial_state(section.states[-1])
        end_state[NX:NX + 3] = section.controls[-1]
        rejoin = _reachable_tail(rejoin, end_state)
        rest = follower.fly(end_state, rejoin)
        if rest is None:
            return "the rest of the plan cannot be re-flown from the local goal"
        new = self._splice(plan, ls, [(section.states, section.controls[:-1]),
                                      (rest.states, rest.controls)])
        if first_conflict(new.t[ls:], new.states[ls:, :3], update.moving, sc.clearance):
            return "the spliced plan still meets a moving obstacle"
        return new

    def fallback(self, plan: Trajectory, t_now: float, conflict_index: int) -> Trajectory:
        """Slow down, hold depth and turn away from the conflict point."""
        now = int(np.searchsorted(plan.t, t_now))
        x = plan.states[now]
        towards = plan.states[conflict_index, :2] - x[:2]
        bearing = np.arctan2(towards[1], towards[0])
        side = np.sign(np.sin(bearing - x[PSI])) or 1.0
        reference = np.array([x[PSI] - side * np.pi / 2, x[2], FALLBACK_SPEED])
        roll = self.sim.rollout(self._root(plan, now), reference, int(FALLBACK_TIME / self.sim.dt))
        states = np.vstack([plan.states[:now + 1], roll.states[1:]])
        controls = np.vstack([plan.controls[:now], roll.controls, roll.controls[-1:]])
        t = np.concatenate([plan.t[:now + 1], plan.t[now] + roll.t[1:]])
        return Trajectory(t, states, controls)

    def _resume(self, plan: Trajectory, version: int, t_now: float, static: list[Obstacle],
                update: ObstacleUpdate, started: float) -> ReplanResult:
        """The plan no longer reaches the goal (a fallback is being flown): plan from LS
        to the goal, or keep falling back."""
        ls = min(int(np.searchsorted(plan.t, t_now + REACTION_TIME)), len(plan.t) - 2)
        outcome = self._to_goal(plan, ls, static, update, started + self.budget)
        stats: dict[str, Any] = {"ls_t": float(plan.t[ls]), "resumed": True}
        stats["latency_ms"] = round(1e3 * (time.perf_counter() - started), 2)
        if isinstance(outcome, Trajectory):
            return ReplanResult(ReplanStatus.REPLANNED, outcome, version + 1,
                                "local_kinodynamic_planning",
                                ({"method": "local_kinodynamic_planning",
                                  "outcome": "ok (LS to the goal)"},), stats)
        return ReplanResult(ReplanStatus.NO_SAFE_REPLAN,
                            self.fallback(plan, t_now, len(plan.t) - 1), version + 1,
                            "fallback_turn_away",
                            ({"method": "local_kinodynamic_planning", "outcome": outcome},),
                            stats)

    def replan(self, plan: Trajectory, version: int, t_now: float,
               update: ObstacleUpdate) -> ReplanResult:
        """Check the remaining plan against ``update`` and repair it if needed."""
        started = time.perf_counter()
        static = updated_obstacles(self.problem.scenario.obstacles, update)
        checker = self._checker(static)
        found = self.conflict(plan, t_now, update, checker)
        stats: dict[str, Any] = {}
        sc = self.problem.scenario
        complete = np.linalg.norm(plan.states[-1, :3] - sc.goal_position) <= sc.goal_radius
        if found is None and complete:
            stats["latency_ms"] = round(1e3 * (time.perf_counter() - started), 2)
            return ReplanResult(ReplanStatus.STILL_VALID, plan, version, stats=stats)
        if found is None:
            return self._resume(plan, version, t_now, static, update, started)
        cp1, cp2 = found
        stats.update(cp1_t=float(plan.t[cp1]), cp2_t=float(plan.t[cp2]),
                     time_to_conflict_s=round(float(plan.t[cp1]) - t_now, 2))
        tried = []
        ls = int(np.searchsorted(plan.t, t_now + REACTION_TIME))
        window = (float(plan.t[cp1]) - SWEEP_MARGIN, float(plan.t[cp2]) + SWEEP_MARGIN)
        lg = self._local_goal(plan, cp2,
                              self._checker(static + swept_obstacles(update.moving, *window)))
        stats.update(ls_t=float(plan.t[min(ls, len(plan.t) - 1)]), lg_t=float(plan.t[lg]))
        near_goal = (np.linalg.norm(plan.states[lg, :3] - sc.goal_position)
                     <= sc.goal_radius + LG_OFFSET)
        if ls < cp1:
            # near the end of the plan the local goal is the mission's goal itself
            outcome = (self._to_goal(plan, ls, static, update, started + self.budget)
                       if near_goal else
                       self._method1(plan, ls, lg, static, update, started + self.budget))
            if isinstance(outcome, Trajectory):
                stats["latency_ms"] = round(1e3 * (time.perf_counter() - started), 2)
                return ReplanResult(ReplanStatus.REPLANNED, outcome, version + 1,
                                    "local_kinodynamic_planning",
                                    ({"method": "local_kinodynamic_planning",
                                      "outcome": "ok"},), stats)
            tried.append({"method": "local_kinodynamic_planning", "outcome": outcome})
        else:
            tried.append({"method": "local_kinodynamic_planning",
                          "outcome": "conflict sooner than the reaction time"})
        stats["latency_ms"] = round(1e3 * (time.perf_counter() - started), 2)
        return ReplanResult(ReplanStatus.NO_SAFE_REPLAN, self.fallback(plan, t_now, cp1),
                            version + 1, "fallback_turn_away", tuple(tried), stats)


def _reachable_tail(points: np.ndarray, state: np.ndarray, ahead: float = 60.0) -> np.ndarray:
    """Drop leading points the vehicle cannot fly to directly: nearer than ``ahead`` m
    (two turning radii) or more than 90 deg off its heading."""
    for i, point in enumerate(points):
        delta = point[:2] - state[:2]
        off = abs(np.arctan2(np.sin(np.arctan2(delta[1], delta[0]) - state[PSI]),
                             np.cos(np.arctan2(delta[1], delta[0]) - state[PSI])))
        if np.linalg.norm(delta) >= ahead and off <= np.pi / 2:
            return points[i:]
    return points[len(points):]
