"""The pieces LRK builds a repaired plan from: local trees, splices, the way back
onto the old plan, the reactive methods' evasive edge, and the checked fallback
manoeuvre spliced in.

Every piece starts from a state of the plan it continues (the closed-loop
state with the plan's actuator positions), so a splice is continuous in
state.  What a splice adds is checked against the static obstacles and, in
space-time, the moving ones; the old plan it joins again is left to the
re-planner's next conflict check.
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from collections.abc import Iterator, Sequence

import numpy as np

from rksp.dynamics.autopilot import bumpless_integrators
from rksp.dynamics.simulator import NX, ClosedLoopSimulator
from rksp.dynamics.state import PSI
from rksp.dynamics.tracking import track_reference, warm_up_tracker
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.flyability import check_flyable, motion_failures
from rksp.planner.core.outcome import Rejection
from rksp.planner.core.problem import Goal, PlanningProblem
from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import MovingObstacle, ValidityChecker, first_conflict
from rksp.planner.lrk.conflict import arc_length
from rksp.planner.lrk.fallback import safest_fallback
from rksp.planner.lrk.joining import join_error, piece, reachable_tail, turn_away_sign
from rksp.planner.lrk.update import FallbackFigures
from rksp.planner.npo.follow import WaypointFollower
from rksp.planner.rkp.motion import MotionValidator
from rksp.planner.rkp.planner import RKPlanner, RKPResult, RKPSettings, Start
from rksp.planner.rkp.sampler import Sampler

REJOIN_SPACING = 40.0    # m between the old plan's points re-flown after a section
EVADE_TIME = 20.0        # s of the reactive methods' evasive edge
JOIN_TIME = 120.0        # s: longest tracking flight until back on the old plan
JOIN_MARGIN = 10.0       # s past the longest join that a spliced plan's check covers
APPROACH_LEGS = 4        # old-plan points flown to by line of sight, at most, before tracking back
APPROACH_STEPS = 1200    # control steps a leg of the approach may take
APPROACH_SEARCH = 3000   # samples of the old plan searched for the approach's end
LOCAL_GOAL_BIAS = 0.1    # local trees: share of samples at the local goal
LOCAL_HINT_BIAS = 0.15   # local trees: share of samples near the detour points
LOCAL_CONNECT = 120.0    # m: local trees' new vertices this near the goal steer to it
CHECKERS = 6             # validity checkers a section builder keeps (the latest obstacle sets)


class SectionBuilder:
    """Builds and splices plan sections for one planning problem."""

    def __init__(self, problem: PlanningProblem, local_iterations: int = 50_000,
                 seed: int = 0) -> None:
        self.problem = problem
        self.local_iterations = local_iterations
        self.seed = seed
        self.sim = ClosedLoopSimulator(problem.vehicle, current=problem.current)
        self.los = ClosedLoopSimulator(problem.vehicle, guidance="los", current=problem.current)
        warm_up_tracker(problem.vehicle, self.sim.dt, problem.current)
        self._checkers: OrderedDict[tuple[float | int, ...],
                                    tuple[tuple[Obstacle, ...], ValidityChecker]] = OrderedDict()

    def checker(self, obstacles: Sequence[Obstacle], clearance: float | None = None
                ) -> ValidityChecker:
        """The validity checker of ``obstacles`` in the problem's bounds, at the problem's
        clearance or ``clearance`` (m); the last ``CHECKERS`` are kept, keyed by the
        obstacles' identity (a call asks for the same set many times, and building the
        FCL tree of a harbour's 800 obstacles takes 3 ms, of 10,000 about 40 ms)."""
        sc = self.problem.scenario
        margin = sc.clearance if clearance is None else float(clearance)
        key = (margin, *map(id, obstacles))
        kept = self._checkers.get(key)
        if kept is not None:
            self._checkers.move_to_end(key)
            return kept[1]
        checker = ValidityChecker(obstacles, margin, sc.bounds_min, sc.bounds_max)
        # the obstacles are held with their checker, so their ids stay theirs
        self._checkers[key] = (tuple(obstacles), checker)
        while len(self._checkers) > CHECKERS:
            self._checkers.popitem(last=False)
        return checker

    def root(self, plan: Trajectory, index: int) -> np.ndarray:
        """The closed-loop state (19) of ``plan`` at sample ``index``: its vehicle state,
        and the actuators where the control held over the step before left them (trimmed
        at the first sample), so a piece flown from here slews from them; the autopilot's
        integrators set so that it holds them (bumpless, see
        :func:`rksp.dynamics.autopilot.bumpless_integrators`)."""
        s = self.sim.initial_state(plan.states[index])
        if index > 0:
            s[NX:NX + 3] = plan.controls[index - 1]
            s[NX + 3:] = bumpless_integrators(plan.states[index], s[NX:NX + 3],
                                              self.problem.vehicle.cruise_speed,
                                              self.problem.vehicle, self.sim.gains,
                                              self.problem.current)
        return s

    def actuators(self, plan: Trajectory, index: int) -> np.ndarray:
        """Rudder (rad), elevator (rad), thrust (N) as they are at sample ``index`` of
        ``plan``, before its step there (see :meth:`root`)."""
        return self.root(plan, index)[NX:NX + 3].copy()

    def tree(self, plan: Trajectory, ls: int, goal: Goal,
             bounds: tuple[np.ndarray, np.ndarray], static: list[Obstacle],
             moving: Sequence[MovingObstacle], deadline: Deadline,
             hints: np.ndarray | None = None) -> RKPResult:
        """A local kinodynamic tree from ``plan`` at LS to ``goal`` inside ``bounds``,
        sampling near ``hints`` too; edges are checked against ``moving`` in space-time.
        EXACT, or APPROXIMATE with the branch nearest the goal."""
        sc = self.problem.scenario
        low, high = bounds
        scenario = dataclasses.replace(sc, obstacles=tuple(static), goal_position=goal.position,
                                       goal_radius=goal.radius, bounds_min=low, bounds_max=high)
        checker = ValidityChecker(static, sc.clearance, low, high)
        local = dataclasses.replace(self.problem, scenario=scenario,
                                    start_state=plan.states[ls].copy(), checker=checker)
        settings = RKPSettings(seed=self.seed, max_iterations=self.local_iterations,
                               goal_connect=LOCAL_CONNECT, goal_chain=1)
        sampler = Sampler(low, high, goal, LOCAL_GOAL_BIAS, hints, LOCAL_HINT_BIAS)
        planner = RKPlanner(local, settings, self.sim, start=Start(self.root(plan, ls),
                                                                   float(plan.t[ls])),
                            goal=goal, sampler=sampler, motion=MotionValidator(checker, moving))
        return planner.solve(deadline)

    def splice(self, plan: Trajectory, ls: int, pieces: list[Trajectory]) -> Trajectory:
        """``plan`` up to LS, then pieces that continue it, each with its own time steps
        (a piece's first state is the previous one's last)."""
        states = np.vstack([plan.states[:ls + 1]] + [p.states[1:] for p in pieces])
        controls = np.vstack([plan.controls[:ls]] + [p.controls[:-1] for p in pieces]
                             + [pieces[-1].controls[-1:]])
        steps = np.concatenate([np.diff(p.t) for p in pieces])
        return Trajectory(np.concatenate([plan.t[:ls + 1], plan.t[ls] + np.cumsum(steps)]),
                          states, controls)

    def rejoin(self, base: Trajectory, ls: int, section: Trajectory, plan: Trajectory,
               resume: int, static: list[Obstacle], moving: Sequence[MovingObstacle]
               ) -> Trajectory | Rejection:
        """``base`` up to LS, the local ``section``, then back onto ``plan`` at or after
        sample ``resume``, the first of these that keeps every flight limit over what is
        new (:meth:`unflyable`; the LQR tracker keeps none but the actuators'): tracked
        straight back onto it (:meth:`track_back`; what is new is checked in space-time,
        the rest of ``plan`` is left to the caller's next conflict check); or first
        brought onto its path by the autopilot (:meth:`approach`) and tracked back from
        there; or ``plan`` re-flown through its points (all checked).  A plan, or why
        there is none."""
        t0 = float(base.t[ls])
        tracked = self.track_back(base, ls, section, plan, resume, static)
        flaw = self._join_flaw(tracked, ls, t0, section.duration, moving)
        if tracked is not None and flaw is None:
            return tracked[0]
        for longer, near in self.approach(section, plan, resume, static):
            via = self.track_back(base, ls, longer, plan, near, static)
            via_flaw = self._join_flaw(via, ls, t0, longer.duration, moving)
            if via is not None and via_flaw is None:
                return via[0]
            flaw = flaw or via_flaw
        flown = self.refly(base, ls, section, plan, resume, static)
        if isinstance(flown, Rejection):
            return flaw or flown
        if first_conflict(flown.t[ls:], flown.states[ls:, :3], moving,
                          self.problem.scenario.clearance):
            return flaw or Rejection("the spliced plan still meets a moving obstacle")
        return self.unflyable(flown, t0, flown.duration) or flown

    def _join_flaw(self, tracked: tuple[Trajectory, int] | None, ls: int, t0: float,
                   duration: float, moving: Sequence[MovingObstacle]) -> Rejection | None:
        """Why a tracked join (the plan and its join index) is not usable, or None."""
        if tracked is None:
            return Rejection("the plan cannot be tracked back onto from the section's end")
        new, joined = tracked
        if first_conflict(new.t[ls:joined + 1], new.states[ls:joined + 1, :3], moving,
                          self.problem.scenario.clearance):
            return Rejection("the way back onto the plan meets a moving obstacle")
        return self.unflyable(new, t0, duration, joined)

    def approach(self, section: Trajectory, plan: Trajectory, resume: int,
                 static: list[Obstacle]) -> Iterator[tuple[Trajectory, int]]:
        """``section`` continued by the autopilot (rate- and pitch-limited, bumpless from
        the section's end) by line of sight through the points of ``plan`` after
        ``resume``, which brings the vehicle onto the plan's path: after each of the
        first ``APPROACH_LEGS`` legs, the section so far and the plan sample nearest its
        end, to track back from with small errors.  Stops at a leg that fails."""
        follower = WaypointFollower(self.los, self.checker(static), self.problem.goal)
        s = self.root(section, len(section.t) - 1)
        points = reachable_tail(self._rejoin_points(plan, resume), s)[:APPROACH_LEGS]
        longer = section
        ahead = slice(resume, min(resume + APPROACH_SEARCH, len(plan.t)))
        for point in points:
            leg = follower.fly_leg(s, point, False, APPROACH_STEPS)
            if leg is None:
                return
            leg_states, leg_controls, s = leg
            longer = self.splice(longer, len(longer.t) - 1,
                                 [piece(leg_states, leg_controls, self.sim.dt)])
            gaps = np.linalg.norm(plan.states[ahead, :3] - longer.states[-1, :3], axis=1)
            yield longer, resume + int(np.argmin(gaps))

    def _rejoin_points(self, plan: Trajectory, resume: int) -> np.ndarray:
        """Points of ``plan`` every ``REJOIN_SPACING`` m of path after sample ``resume``."""
        arc = arc_length(plan.states[resume:, :3])
        marks = np.searchsorted(arc, np.arange(REJOIN_SPACING, arc[-1], REJOIN_SPACING))
        return plan.states[resume + marks, :3] if len(marks) else np.zeros((0, 3))

    def track_back(self, base: Trajectory, ls: int, section: Trajectory, plan: Trajectory,
                   resume: int, static: list[Obstacle]) -> tuple[Trajectory, int] | None:
        """From the section's end, fly the rest of ``plan`` (from its sample nearest the
        end, near ``resume``) with the LQR tracker: the state comes back onto ``plan``
        within the join tolerances inside ``JOIN_TIME`` and then stays on it (to about a
        micrometre), so the whole rest is the tracked flight and the splice has no jump.
        (Should that flight end outside the goal ball where ``plan`` ends inside, ``plan``
        itself follows the join instead, a jump within the tolerances.)  Returns the
        spliced plan and the index where it joins, or None if the state does not come
        back or the flight to the join is invalid."""
        end = section.states[-1]
        window = np.arange(max(resume - 100, 0), min(resume + 300, len(plan.t) - 1))
        if not len(window):
            return None
        j = int(window[np.argmin(np.linalg.norm(plan.states[window, :3] - end[:3], axis=1))])
        rest = Trajectory(plan.t[j:], plan.states[j:], plan.controls[j:])
        if len(rest.t) < 2:
            return None
        flown, applied = track_reference(self.problem.vehicle, end, section.controls[-1],
                                          rest.t, rest.states, rest.controls,
                                          float(section.t[-1] - section.t[-2]),
                                          self.problem.current)
        error = join_error(flown, rest.states)
        joined = np.nonzero((error <= 1.0) & (rest.t - rest.t[0] <= JOIN_TIME))[0]
        if not len(joined):
            return None
        k = max(int(joined[0]), 1)
        if self.checker(static).valid_prefix(flown[:k + 1, :3]) <= k:
            return None
        if self._in_goal(flown[-1]) or not self._in_goal(rest.states[-1]):
            tracked = Trajectory(rest.t, flown, np.vstack([applied, applied[-1:]]))
            return self.splice(base, ls, [section, tracked]), ls + len(section.t) - 1 + k
        head = Trajectory(rest.t[:k + 1], flown[:k + 1], np.vstack([applied[:k], applied[k - 1:k]]))
        tail = Trajectory(rest.t[k:], rest.states[k:], rest.controls[k:])
        return self.splice(base, ls, [section, head, tail]), ls + len(section.t) - 1 + k

    def unflyable(self, plan: Trajectory, t0: float, duration: float,
                  joined: int | None = None) -> Rejection | None:
        """Why the part of a spliced ``plan`` that is new is not flyable (None when it is):
        the flyability check from the sample before the section (starting at ``t0`` s and
        lasting ``duration`` s) to ``JOIN_MARGIN`` s past the sample ``joined`` where a
        tracked flight is back on the old plan (by default: past the longest join,
        ``JOIN_TIME`` s after the section), which covers the way back onto it; after that
        the plan is the old one, to about a micrometre.  (The plan a call returns is
        checked whole.)"""
        first = max(int(np.searchsorted(plan.t, t0)) - 1, 0)
        end = (t0 + duration + JOIN_TIME if joined is None
               else float(plan.t[min(joined, len(plan.t) - 1)]))
        last = int(np.searchsorted(plan.t, end + JOIN_MARGIN))
        window = Trajectory(plan.t[first:last + 1], plan.states[first:last + 1],
                            plan.controls[first:last + 1])
        before = plan.controls[first - 1] if first > 0 else None
        # the LQR tracker's joins fail mostly on pitch and the Euler rates (28 of 44 on
        # the service bench's pattern, up to 18.7 deg of pitch): those checks first
        motion = motion_failures(window, self.problem.vehicle)
        if motion is not None:
            return Rejection(f"not flyable: {motion}")
        # clearance is not asked here: what is new is checked against the obstacles
        # where it is built, and past the join the plan is the old one, whose remaining
        # conflicts are the caller's (the plan a call returns is checked whole)
        report = check_flyable(window, self.problem, static=[], moving=(),
                               initial_control=before)
        return None if report.passed else Rejection(f"not flyable: {report.reason}")

    def _in_goal(self, state: np.ndarray) -> bool:
        return self.problem.goal.contains(state)

    def refly(self, base: Trajectory, ls: int, section: Trajectory, plan: Trajectory,
              resume: int, static: list[Obstacle]) -> Trajectory | Rejection:
        """``base`` up to LS, the local ``section``, then ``plan`` re-flown through its
        points after sample ``resume`` by line of sight."""
        follower = WaypointFollower(self.los, self.checker(static), self.problem.goal)
        end_state = self.root(section, len(section.t) - 1)
        rest = follower.fly(end_state, reachable_tail(self._rejoin_points(plan, resume),
                                                      end_state))
        if rest is None:
            return Rejection("the plan can neither be tracked back onto nor re-flown from the end")
        return self.splice(base, ls, [section, piece(rest.states, rest.controls, self.sim.dt)])

    def evasive(self, plan: Trajectory, t_now: float, cp1: int, static: list[Obstacle],
                moving: Sequence[MovingObstacle]) -> tuple[Trajectory, int] | Rejection:
        """The plan up to now plus an evasive edge (turn 30 deg away from the conflict,
        hold depth, cruise, ``EVADE_TIME`` s): the base of the reactive methods, with its
        end, the second local start SLS.  Or why there is none."""
        now = int(np.searchsorted(plan.t, t_now))
        p = self.problem.vehicle
        away = turn_away_sign(plan, now, cp1)
        reference = np.array([plan.states[now, PSI] - away * p.yaw_cmd_step_max,
                              plan.states[now, 2], p.cruise_speed])
        roll = self.sim.rollout(self.root(plan, now), reference, round(EVADE_TIME / self.sim.dt))
        if self.checker(static).valid_prefix(roll.states[:, :3]) < len(roll.states):
            return Rejection("the evasive edge is not collision-free")
        if first_conflict(plan.t[now] + roll.t, roll.states[:, :3], moving,
                          self.problem.scenario.clearance):
            return Rejection("the evasive edge meets a moving obstacle")
        base = self.splice(plan, now, [piece(roll.states, roll.controls, self.sim.dt)])
        return base, len(base.t) - 1

    def fallback(self, plan: Trajectory, t_now: float, conflict_index: int,
                 static: list[Obstacle], moving: Sequence[MovingObstacle]
                 ) -> tuple[Trajectory, FallbackFigures]:
        """The plan up to now, then the safest checked fallback manoeuvre
        (:func:`rksp.planner.lrk.fallback.safest_fallback`), turning away from the sample
        ``conflict_index``; and what was found of it."""
        now = int(np.searchsorted(plan.t, t_now))
        manoeuvre, figures = safest_fallback(self.sim, self.root(plan, now),
                                             float(plan.t[now]),
                                             -turn_away_sign(plan, now, conflict_index),
                                             self.checker(static), moving)
        return self.splice(plan, now, [manoeuvre]), figures
