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
LG2).  Before them the autopilot's detour (:mod:`rksp.planner.lrk.detour`);
between 2 and 3, where no section of 1-2 rejoins the plan (earlier detours
may have pushed it against the bounds), a local tree from LS to the mission's
goal over the whole bounds, the plan's rest given up
(``LOCAL_PLANNING_TO_GOAL``, with half the time left).  The local trees
sample a box around the section with a share of their samples near detour
points beside the conflict.  Every new section is
spliced continuously in state and checked in space-time
(:mod:`rksp.planner.lrk.sections`); if all fail, the safest checked fallback manoeuvre
(:mod:`rksp.planner.lrk.fallback`), which says whether it is clear.

Reaction-time rule: LS is the plan's sample ``reaction_time`` seconds
(default ``REACTION_TIME``) after the request time - the re-planning
budget plus a margin for sending the new section - and must come before
CP1; otherwise methods 1 and 2 do not apply.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np

from rksp.planner.core.deadline import Deadline
from rksp.planner.core.energy import in_water
from rksp.planner.core.flyability import check_flyable
from rksp.planner.core.outcome import Rejection, ReplanStatus
from rksp.planner.core.problem import Goal, PlanningProblem
from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import MovingObstacle, first_conflict, swept_obstacles
from rksp.planner.lrk.conflict import (
    LG_OFFSET,
    Detours,
    detour_points,
    find_conflict,
    local_goal,
)
from rksp.planner.lrk.detour import detours
from rksp.planner.lrk.section_refine import SplicedSection, prepare, refine_spliced
from rksp.planner.lrk.sections import SectionBuilder
from rksp.planner.lrk.update import (
    CallRecord,
    ConflictFigures,
    MethodAttempt,
    ObstacleUpdate,
    RemainingConflict,
    ReplanMethod,
    ReplanResult,
    updated_obstacles,
)

REACTION_TIME = 5.0      # s from the request to LS
LG_RADIUS = 15.0         # m, local goal ball
SWEEP_MARGIN = 40.0      # s around the conflict over which moving obstacles are swept
LOCAL_MARGIN = 80.0      # m around the LS..LG section: the local tree's sampling box
LOCAL_SHARE = 0.6        # share of the budget for methods 1-2 (the rest: 3-4)
TO_GOAL_SHARE = 0.5      # share of what is left then for the local tree to the goal
MAX_REPAIRS = 3          # conflicts repaired in one call, in order along the plan

Outcome: TypeAlias = Trajectory | Rejection   # a plan, or why a method gave none
Tried = list[tuple[ReplanMethod, Outcome]]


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
    detours: Detours

    @property
    def hints(self) -> np.ndarray:
        """The detours' points, which bias the local trees' sampling."""
        return self.detours.points


class Replanner:
    """Re-plans one problem's trajectory against obstacle updates.

    Parameters
    ----------
    budget : s of wall time of a call that brings no deadline of its own
        (``LOCAL_SHARE`` of it for methods 1-2).
    reaction_time : s from the request to LS.
    local_iterations : iteration cap of each local tree.
    refine : refine the new section by NPO when at least ``REFINE_MIN`` s of the
        deadline are left (the solvers are then built here, once per process).
    detour : try the autopilot's detour beside a conflict before methods 1-2 (off: the
        seed's methods alone).
    """

    def __init__(self, problem: PlanningProblem, budget: float = 1.0,
                 reaction_time: float = REACTION_TIME, local_iterations: int = 50_000,
                 refine: bool = True, detour: bool = True) -> None:
        self.problem = problem
        self.detour = detour
        self.budget = budget
        self.reaction_time = reaction_time
        self.refine = refine
        self.sections = SectionBuilder(problem, local_iterations)
        if refine:
            prepare(problem)

    def replan(self, plan: Trajectory, version: int, t_now: float, update: ObstacleUpdate,
               deadline: Deadline | None = None) -> ReplanResult:
        """Check the remaining plan against ``update`` and repair it if needed, by
        ``deadline`` (default: ``budget`` s from now); the plan returned carries its
        velocity through the water."""
        result = self._replan(plan, version, t_now, update, deadline)
        return dataclasses.replace(result,
                                   trajectory=in_water(result.trajectory, self.problem.current))

    def _replan(self, plan: Trajectory, version: int, t_now: float, update: ObstacleUpdate,
                deadline: Deadline | None) -> ReplanResult:
        deadline = deadline or Deadline.after(self.budget)
        call = CallRecord(deadline, deadline.share(LOCAL_SHARE))
        static = updated_obstacles(self.problem.scenario.obstacles, update)
        checker = self.sections.checker(static)
        found = find_conflict(plan, t_now, checker, update.moving)
        if found is None and self.problem.goal.contains(plan.states[-1]):
            return ReplanResult(ReplanStatus.STILL_VALID, plan, version, None, (),
                                call.stats())
        if found is None:
            return self._resume(plan, version, t_now, static, update.moving, call)
        current, method = plan, None
        tried: Tried = []
        conflict: ConflictFigures | None = None
        remaining: tuple[int, int] | None = found
        # conflicts are repaired in order along the plan, each on the previous repair
        for _ in range(MAX_REPAIRS):
            if remaining is None:
                break
            repaired, attempts, figures = self._repair(current, t_now, remaining, static,
                                                       update, call)
            tried += attempts
            conflict = conflict or figures
            if repaired is None:
                break
            method = method or repaired[0]
            current = repaired[1]
            remaining = find_conflict(current, t_now, checker, update.moving)
        if method is not None:
            refined = self._refined(call, current, t_now, update.moving)
            if refined is not current:       # (unrefined: its conflicts are known)
                current, remaining = refined, find_conflict(refined, t_now, checker,
                                                            update.moving)
        if method is not None and not self._check(call, current, t_now, static,
                                                  update.moving, remaining is not None):
            # never returned as a success: the methods' plan is dropped for the fallback
            tried.append((method, Rejection(f"the repaired plan is not flyable: "
                                            f"{call.flyability and call.flyability.reason}")))
            method = None
        if method is None:
            fallback, manoeuvre = self.sections.fallback(plan, t_now, found[0], static,
                                                         update.moving)
            self._check(call, fallback, t_now, static, update.moving)
            return ReplanResult(ReplanStatus.NO_SAFE_REPLAN, fallback, version + 1,
                                ReplanMethod.FALLBACK, _attempts(tried),
                                call.stats(conflict, fallback=manoeuvre))
        left = None
        if remaining is not None:
            cp1_t = float(current.t[remaining[0]])
            left = RemainingConflict(cp1_t, round(cp1_t - t_now, 2))
        return ReplanResult(ReplanStatus.REPLANNED, current, version + 1, method,
                            _attempts(tried), call.stats(conflict, left))

    def _check(self, call: CallRecord, plan: Trajectory, t_now: float, static: list[Obstacle],
               moving: Sequence[MovingObstacle], conflict_left: bool = False) -> bool:
        """The flyability check of the plan a call returns from ``t_now`` (s) on (what was
        flown before is history: the moving obstacles' predictions do not reach back to
        it): section, join and rest, against the obstacles it knows, the moving ones at
        each sample's time; recorded for the call's stats.  Whether it passed, its
        clearance checks aside when the plan is returned with a known conflict left
        (reported, for the next call)."""
        now = min(max(int(np.searchsorted(plan.t, t_now, side="right")) - 1, 0),
                  len(plan.t) - 2)
        ahead = Trajectory(plan.t[now:], plan.states[now:], plan.controls[now:])
        before = plan.controls[now - 1] if now > 0 else None
        call.flyability = report = check_flyable(ahead, self.problem, static=static,
                                                 moving=moving, initial_control=before)
        clearance = {"static_clearance", "moving_clearance"}
        return report.passed or (conflict_left and set(report.failed) <= clearance)

    def _repair(self, plan: Trajectory, t_now: float, found: tuple[int, int],
                static: list[Obstacle], update: ObstacleUpdate, call: CallRecord
                ) -> tuple[tuple[ReplanMethod, Trajectory] | None, Tried, ConflictFigures]:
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
        figures = ConflictFigures(float(plan.t[cp1]), float(plan.t[cp2]),
                                  round(float(plan.t[cp1]) - t_now, 2),
                                  float(plan.t[min(ls, len(plan.t) - 1)]), float(plan.t[lg]),
                                  len(conflict.hints))
        tried = self._methods(conflict, ls, call)
        for method, outcome in tried:
            if isinstance(outcome, Trajectory):
                return (method, outcome), tried, figures
        return None, tried, figures

    def _methods(self, c: _Conflict, ls: int, call: CallRecord) -> Tried:
        """The four methods of section 3.3 in order (the detour before them, the local
        tree to the goal between 2 and 3), until one gives a plan."""
        tried: Tried = []
        if ls >= c.cp1:
            reason = Rejection("conflict sooner than the reaction time")
            tried += [(ReplanMethod.LOCAL_KINODYNAMIC_PLANNING, reason),
                      (ReplanMethod.LOCAL_TREE_PATH_EXTRACTION, reason)]
        else:
            if self.detour:
                tried.append((ReplanMethod.AUTOPILOT_DETOUR, self._detour(c, ls, call)))
                if isinstance(tried[-1][1], Trajectory):
                    return tried
            tried += self._tree_methods(c, ls, call)
        if any(isinstance(outcome, Trajectory) for _, outcome in tried):
            return tried
        evasive = self.sections.evasive(c.plan, c.t_now, c.cp1, c.static, c.moving)
        if isinstance(evasive, Rejection):
            return [*tried, (ReplanMethod.REACTIVE_KINODYNAMIC_PLANNING, evasive),
                    (ReplanMethod.REACTIVE_LOCAL_TREE_PATH_EXTRACTION, evasive)]
        base, sls = evasive
        return tried + self._local_methods(c, base, sls, call.deadline, call,
                                           (ReplanMethod.REACTIVE_KINODYNAMIC_PLANNING,
                                            ReplanMethod.REACTIVE_LOCAL_TREE_PATH_EXTRACTION))

    def _tree_methods(self, c: _Conflict, ls: int, call: CallRecord) -> Tried:
        """Methods 1-2 from LS towards LG (near the plan's end, method 1 to the mission's
        goal itself); where no section of theirs rejoins the plan, a local tree to the
        goal (``LOCAL_PLANNING_TO_GOAL``)."""
        sc = self.problem.scenario
        if np.linalg.norm(c.plan.states[c.lg, :3] - sc.goal_position) <= (
                sc.goal_radius + LG_OFFSET):
            return [(ReplanMethod.LOCAL_KINODYNAMIC_PLANNING,
                     self._to_goal(c.plan, ls, c.static, c.moving, call.local, call,
                                   c.hints))]
        tried = self._local_methods(c, c.plan, ls, call.local, call,
                                    (ReplanMethod.LOCAL_KINODYNAMIC_PLANNING,
                                     ReplanMethod.LOCAL_TREE_PATH_EXTRACTION))
        if not any(isinstance(outcome, Trajectory) for _, outcome in tried):
            # boxed in beside the plan (pushed to the bounds by earlier detours, say):
            # give up its rest and plan to the goal from LS
            tried.append((ReplanMethod.LOCAL_PLANNING_TO_GOAL, self._to_goal(
                c.plan, ls, c.static, c.moving, call.deadline.share(TO_GOAL_SHARE), call,
                c.hints)))
        return tried

    def _detour(self, c: _Conflict, ls: int, call: CallRecord) -> Outcome:
        """The autopilot flies from before CP1 a route beside the conflict and back onto
        the plan (:func:`rksp.planner.lrk.detour.detours`: past a side's chain, along a
        shifted copy of the plan's path, or the lattice route), joined to the plan's
        rest as a local tree's section is: the first that joins, or why none did."""
        outcome: Outcome = Rejection("none of the detours beside the conflict could be"
                                     " flown back onto the plan")

        def join(start: int, end: int, in_goal: bool) -> Callable[[Trajectory], Outcome]:
            if in_goal:
                return lambda piece: self._joined_at_goal(c.plan, start, piece, c.static,
                                                          c.moving)
            return lambda piece: self.sections.rejoin(c.plan, start, piece, c.plan, end,
                                                      c.static, c.moving)

        for section, start, end in detours(self.sections, c.plan, ls, c.cp1, c.cp2,
                                           c.detours.chains, c.lg, c.static, c.moving,
                                           call.local):
            in_goal = end == len(c.plan.t) - 1     # the section ends in the goal region
            outcome = self._finish(section, float(c.plan.t[start]),
                                   self.sections.actuators(c.plan, start), call,
                                   join(start, end, in_goal), c.static, c.moving,
                                   self.problem.goal if in_goal else None)
            if isinstance(outcome, Trajectory) or call.local.expired():
                break
        return outcome

    def _local_methods(self, c: _Conflict, base: Trajectory, ls: int, deadline: Deadline,
                       call: CallRecord, names: tuple[ReplanMethod, ReplanMethod]) -> Tried:
        """One local tree from ``base`` at ``ls`` towards LG; first its path to LG
        (``names[0]``), else the extraction of its branch nearest LG continued towards the
        frontier local goal LG2, ``LG_OFFSET`` m further (``names[1]``)."""
        sc, plan = self.problem.scenario, c.plan
        first = min(int(np.searchsorted(plan.t, base.t[ls])), c.lg)
        around = np.vstack([base.states[ls:ls + 1, :3], plan.states[first:c.lg + 1, :3]])
        bounds = (np.maximum(around.min(axis=0) - LOCAL_MARGIN, sc.bounds_min),
                  np.minimum(around.max(axis=0) + LOCAL_MARGIN, sc.bounds_max))
        lg_goal = Goal(plan.states[c.lg, :3].copy(), LG_RADIUS, float(plan.states[c.lg, 5]))
        tree = self.sections.tree(base, ls, lg_goal, bounds, c.static, c.moving, deadline,
                                  c.hints)
        outcomes: Tried = []
        if tree.status.is_success and tree.trajectory is not None:
            outcome = self._finish(tree.trajectory, float(base.t[ls]),
                                   self.sections.actuators(base, ls), call,
                                   lambda section: self.sections.rejoin(
                                       base, ls, section, plan, c.lg, c.static, c.moving),
                                   c.static, c.moving)
            outcomes.append((names[0], outcome))
            if isinstance(outcome, Trajectory):
                return outcomes
        else:
            outcomes.append((names[0], Rejection(
                f"local tree did not reach LG ({tree.status.value})")))
        if tree.trajectory is None:
            outcomes.append((names[1], Rejection("the local tree has no branch to extract")))
            return outcomes
        lg2 = local_goal(plan, c.lg, self.sections.checker(c.static))
        outcomes.append((names[1], self._finish(
            tree.trajectory, float(base.t[ls]), self.sections.actuators(base, ls), call,
            lambda section: self.sections.rejoin(
                base, ls, section, plan, lg2, c.static, c.moving), c.static, c.moving)))
        return outcomes

    def _finish(self, section: Trajectory, t0: float, actuators: np.ndarray, call: CallRecord,
                join: Callable[[Trajectory], Outcome], static: list[Obstacle],
                moving: Sequence[MovingObstacle], goal: Goal | None = None) -> Outcome:
        """The plan ``join`` makes with ``section`` (starting at ``t0`` s, the actuators at
        ``actuators`` before it), or why there is none.  Records the time to the plan,
        the new section's time span, and the section as the one to refine once every
        conflict of the call is repaired (:meth:`_refined`)."""
        plain = join(section)
        if isinstance(plain, Rejection):
            return plain
        call.plan_ms = call.ms()
        call.section_t = (round(t0, 3), round(t0 + section.duration, 3))
        call.pending = SplicedSection(section, t0, actuators, join, static, moving, goal)
        return plain

    def _refined(self, call: CallRecord, plan: Trajectory, t_now: float,
                 moving: Sequence[MovingObstacle]) -> Trajectory:
        """``plan`` with its last re-planned section refined in what is left of the
        deadline (:func:`rksp.planner.lrk.section_refine.refine_spliced`), or ``plan``."""
        if not self.refine or not isinstance(call.pending, SplicedSection):
            return plan
        better, call.refinement, span = refine_spliced(self.problem, self.sections,
                                                       call.pending, plan, t_now, moving,
                                                       call.deadline)
        call.section_t = span or call.section_t
        return better

    def _to_goal(self, plan: Trajectory, ls: int, static: list[Obstacle],
                 moving: Sequence[MovingObstacle], deadline: Deadline, call: CallRecord,
                 hints: np.ndarray | None = None) -> Outcome:
        """Local kinodynamic planning from LS straight to the mission's goal ball (near the
        end of a plan, or for a plan that no longer reaches it after a fallback)."""
        sc = self.problem.scenario
        tree = self.sections.tree(plan, ls, self.problem.goal, (sc.bounds_min, sc.bounds_max),
                                  static, moving, deadline, hints)
        if not tree.status.is_success or tree.trajectory is None:
            return Rejection(f"local tree did not reach the goal ({tree.status.value})")
        return self._finish(tree.trajectory, float(plan.t[ls]),
                            self.sections.actuators(plan, ls), call,
                            lambda section: self._joined_at_goal(plan, ls, section, static,
                                                                 moving),
                            static, moving, self.problem.goal)

    def _joined_at_goal(self, plan: Trajectory, ls: int, section: Trajectory,
                        static: list[Obstacle], moving: Sequence[MovingObstacle]) -> Outcome:
        new = self.sections.splice(plan, ls, [section])
        if first_conflict(new.t[ls:], new.states[ls:, :3], moving,
                          self.problem.scenario.clearance):
            return Rejection("the spliced plan meets a moving obstacle")
        return self.sections.unflyable(new, float(plan.t[ls]), section.duration) or new

    def _resume(self, plan: Trajectory, version: int, t_now: float, static: list[Obstacle],
                moving: Sequence[MovingObstacle], call: CallRecord) -> ReplanResult:
        """The plan no longer reaches the goal (a fallback is being flown): plan from LS
        to the goal, or keep falling back."""
        ls = min(int(np.searchsorted(plan.t, t_now + self.reaction_time)), len(plan.t) - 2)
        outcome = self._to_goal(plan, ls, static, moving, call.deadline, call)
        method = ReplanMethod.LOCAL_KINODYNAMIC_PLANNING
        if isinstance(outcome, Trajectory):
            outcome = self._refined(call, outcome, t_now, moving)
            if not self._check(call, outcome, t_now, static, moving):
                outcome = Rejection(f"the plan to the goal is not flyable: "
                                    f"{call.flyability and call.flyability.reason}")
        if isinstance(outcome, Trajectory):
            return ReplanResult(ReplanStatus.REPLANNED, outcome, version + 1, method,
                                (MethodAttempt(method, True, "LS to the goal"),),
                                call.stats(resumed_from_t=float(plan.t[ls])))
        fallback, figures = self.sections.fallback(plan, t_now, len(plan.t) - 1, static,
                                                   moving)
        self._check(call, fallback, t_now, static, moving)
        return ReplanResult(ReplanStatus.NO_SAFE_REPLAN, fallback, version + 1,
                            ReplanMethod.FALLBACK, (MethodAttempt(method, False, outcome.reason),),
                            call.stats(resumed_from_t=float(plan.t[ls]), fallback=figures))


def _attempts(tried: Tried) -> tuple[MethodAttempt, ...]:
    return tuple(MethodAttempt(method, isinstance(outcome, Trajectory),
                               "" if isinstance(outcome, Trajectory) else outcome.reason)
                 for method, outcome in tried)
