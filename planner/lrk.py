"""LRK (first part): local re-planning around obstacle updates (section 3.3/3.4).

Conflict detection on the remaining trajectory (static updates, and moving
obstacles in space-time) gives the collision points CP1/CP2, the local start
LS and the local goal LG.  The four methods of the paper are tried in order,
each reported by name: 1. local kinodynamic planning (a local tree LS -> LG,
then the rest of the plan re-flown through its own points); 2. local tree
path extraction (that tree's branch nearest LG, continued towards the
frontier local goal LG2 further on); 3. reactive kinodynamic planning (an
evasive edge from the current state, then a local tree from its end, the
second local start SLS, to LG); 4. reactive-local tree path extraction
(that tree's branch, towards LG2).  Every new section is spliced
continuously in state and checked in space-time; if all fail, the safe
fallback manoeuvre.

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
from planner.result import PlanResult, Trajectory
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
EVADE_TIME = 20.0        # s of the reactive methods' evasive edge
LOCAL_SHARE = 0.6        # share of the budget for methods 1-2 (the rest: 3-4)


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

    def __init__(self, problem: PlanningProblem, budget: float = 1.0,
                 reaction_time: float = REACTION_TIME) -> None:
        self.problem = problem
        self.budget = budget
        self.reaction_time = reaction_time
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
                    deadline: float) -> PlanResult:
        """A local kinodynamic tree from the plan's state at LS to a goal ball (with a
        heading, if given); its edges are checked against moving obstacles in space-time.
        The result is EXACT, or APPROXIMATE with the branch nearest the goal."""
        sc = self.problem.scenario
        low, high = bounds
        scenario = dataclasses.replace(sc, obstacles=tuple(static), goal_position=goal,
                                       goal_radius=radius, bounds_min=low, bounds_max=high)
        checker = ValidityChecker(static, sc.clearance, low, high)
        local = PlanningProblem(scenario, self.problem.vehicle, plan.states[ls].copy(), checker)
        budget = max(deadline - time.perf_counter(), 0.05)
        return RKPlanner(local, RKPSettings(time_budget=budget), self.sim,
                         root=self._root(plan, ls), goal_heading=heading,
                         t_root=float(plan.t[ls]), moving=update.moving).solve()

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
        """Local kinodynamic planning from LS straight to the mission's goal ball (near the
        end of a plan, or for a plan that no longer reaches it after a fallback)."""
        sc = self.problem.scenario
        tree = self._local_tree(plan, ls, sc.goal_position, sc.goal_radius, None,
                                (sc.bounds_min, sc.bounds_max), static, update, deadline)
        if not tree.status.is_success or tree.trajectory is None:
            return f"local tree did not reach the goal ({tree.status.value})"
        section = tree.trajectory
        return self._splice(plan, ls, [(section.states, section.controls[:-1])])

    def _continue(self, base: Trajectory, ls: int, section: Trajectory, plan: Trajectory,
                  resume: int, static: list[Obstacle], update: ObstacleUpdate
                  ) -> Trajectory | str:
        """``base`` up to LS, the local ``section``, then ``plan`` re-flown through its
        points after sample ``resume``; checked in space-time."""
        sc = self.problem.scenario
        follower = WaypointFollower(self.los, self._checker(static), sc.goal_position,
                                    sc.goal_radius)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(
            np.diff(plan.states[resume:, :3], axis=0), axis=1))])
        marks = np.searchsorted(arc, np.arange(REJOIN_SPACING, arc[-1], REJOIN_SPACING))
        rejoin = plan.states[resume + marks, :3] if len(marks) else np.zeros((0, 3))
        end_state = self.sim.initial_state(section.states[-1])
        end_state[NX:NX + 3] = section.controls[-1]
        rest = follower.fly(end_state, _reachable_tail(rejoin, end_state))
        if rest is None:
            return "the rest of the plan cannot be re-flown from the section's end"
        new = self._splice(base, ls, [(section.states, section.controls[:-1]),
                                      (rest.states, rest.controls)])
        if first_conflict(new.t[ls:], new.states[ls:, :3], update.moving, sc.clearance):
            return "the spliced plan still meets a moving obstacle"
        return new

    def _local_methods(self, base: Trajectory, ls: int, plan: Trajectory, lg: int,
                       static: list[Obstacle], update: ObstacleUpdate, deadline: float,
                       names: tuple[str, str]) -> list[tuple[str, Trajectory | str]]:
        """One local tree from ``base`` at ``ls`` towards LG; first its path to LG
        (``names[0]``), else the extraction of its branch nearest LG continued towards the
        frontier local goal LG2, ``LG_OFFSET`` m further (``names[1]``)."""
        sc = self.problem.scenario
        first = min(int(np.searchsorted(plan.t, base.t[ls])), lg)
        around = np.vstack([base.states[ls:ls + 1, :3], plan.states[first:lg + 1, :3]])
        bounds = (np.maximum(around.min(axis=0) - LOCAL_MARGIN, sc.bounds_min),
                  np.minimum(around.max(axis=0) + LOCAL_MARGIN, sc.bounds_max))
        tree = self._local_tree(base, ls, plan.states[lg, :3].copy(), LG_RADIUS,
                                float(plan.states[lg, PSI]), bounds, static, update, deadline)
        outcomes: list[tuple[str, Trajectory | str]] = []
        if tree.status.is_success and tree.trajectory is not None:
            outcome = self._continue(base, ls, tree.trajectory, plan, lg, static, update)
            outcomes.append((names[0], outcome))
            if isinstance(outcome, Trajectory):
                return outcomes
        else:
            outcomes.append((names[0], f"local tree did not reach LG ({tree.status.value})"))
        if tree.trajectory is None:
            outcomes.append((names[1], "the local tree has no branch to extract"))
            return outcomes
        lg2 = self._local_goal(plan, lg, self._checker(static))
        outcomes.append((names[1], self._continue(base, ls, tree.trajectory, plan, lg2, static,
                                                  update)))
        return outcomes

    def _evasive_base(self, plan: Trajectory, t_now: float, cp1: int, static: list[Obstacle],
                      update: ObstacleUpdate) -> tuple[Trajectory, int] | str:
        """The plan up to now plus an evasive edge (turn 30 deg away from the conflict,
        hold depth, cruise, ``EVADE_TIME`` s): the base of the reactive methods, with its
        end, the second local start SLS."""
        now = int(np.searchsorted(plan.t, t_now))
        x = plan.states[now]
        towards = plan.states[cp1, :2] - x[:2]
        side = np.sign(np.sin(np.arctan2(towards[1], towards[0]) - x[PSI])) or 1.0
        reference = np.array([x[PSI] - side * self.problem.vehicle.yaw_cmd_step_max, x[2],
                              self.problem.vehicle.cruise_speed])
        roll = self.sim.rollout(self._root(plan, now), reference, round(EVADE_TIME / self.sim.dt))
        if self._checker(static).valid_prefix(roll.states[:, :3]) < len(roll.states):
            return "the evasive edge is not collision-free"
        if first_conflict(plan.t[now] + roll.t, roll.states[:, :3], update.moving,
                          self.problem.scenario.clearance):
            return "the evasive edge meets a moving obstacle"
        base = self._splice(plan, now, [(roll.states, roll.controls)])
        return base, len(base.t) - 1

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
        ls = min(int(np.searchsorted(plan.t, t_now + self.reaction_time)), len(plan.t) - 2)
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
        ls = int(np.searchsorted(plan.t, t_now + self.reaction_time))
        window = (float(plan.t[cp1]) - SWEEP_MARGIN, float(plan.t[cp2]) + SWEEP_MARGIN)
        lg = self._local_goal(plan, cp2,
                              self._checker(static + swept_obstacles(update.moving, *window)))
        stats.update(ls_t=float(plan.t[min(ls, len(plan.t) - 1)]), lg_t=float(plan.t[lg]))
        tried = self._methods(plan, t_now, ls, cp1, lg, static, update, started)
        stats["latency_ms"] = round(1e3 * (time.perf_counter() - started), 2)
        for name, outcome in tried:
            if isinstance(outcome, Trajectory):
                return ReplanResult(ReplanStatus.REPLANNED, outcome, version + 1, name,
                                    _report(tried), stats)
        return ReplanResult(ReplanStatus.NO_SAFE_REPLAN, self.fallback(plan, t_now, cp1),
                            version + 1, "fallback_turn_away", _report(tried), stats)

    def _methods(self, plan: Trajectory, t_now: float, ls: int, cp1: int, lg: int,
                 static: list[Obstacle], update: ObstacleUpdate,
                 started: float) -> list[tuple[str, Trajectory | str]]:
        """The four methods of section 3.3 in order, until one gives a plan."""
        sc = self.problem.scenario
        tried: list[tuple[str, Trajectory | str]] = []
        local_deadline = started + LOCAL_SHARE * self.budget
        if ls >= cp1:
            reason = "conflict sooner than the reaction time"
            tried += [("local_kinodynamic_planning", reason),
                      ("local_tree_path_extraction", reason)]
        elif np.linalg.norm(plan.states[lg, :3] - sc.goal_position) <= sc.goal_radius + LG_OFFSET:
            # near the end of the plan the local goal is the mission's goal itself
            tried.append(("local_kinodynamic_planning",
                          self._to_goal(plan, ls, static, update, local_deadline)))
        else:
            tried += self._local_methods(plan, ls, plan, lg, static, update, local_deadline,
                                         ("local_kinodynamic_planning",
                                          "local_tree_path_extraction"))
        if any(isinstance(outcome, Trajectory) for _, outcome in tried):
            return tried
        evasive = self._evasive_base(plan, t_now, cp1, static, update)
        if isinstance(evasive, str):
            return [*tried, ("reactive_kinodynamic_planning", evasive),
                    ("reactive_local_tree_path_extraction", evasive)]
        base, sls = evasive
        return tried + self._local_methods(base, sls, plan, lg, static, update,
                                           started + self.budget,
                                           ("reactive_kinodynamic_planning",
                                            "reactive_local_tree_path_extraction"))


def _report(tried: list[tuple[str, Trajectory | str]]) -> tuple[dict[str, Any], ...]:
    return tuple({"method": name, "outcome": "ok" if isinstance(outcome, Trajectory)
                  else outcome} for name, outcome in tried)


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
