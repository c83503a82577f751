"""RKP: the randomized kinodynamic planner (Algorithm 1 of the seed paper).

A kinodynamic RRT whose edges are closed-loop simulations of the 6-DOF
vehicle (:class:`rksp.planner.rkp.steer.Steer`).  Random states come from a
:class:`~rksp.planner.rkp.sampler.Sampler` driven by a Mersenne Twister
(``numpy.random.MT19937``, the paper's RNG); the nearest vertex minimises the
Euclidean distance (lambda = 2) plus ``heading_weight`` times the turn the
vertex would need towards the sample, over the ``neighbours`` nearest
vertices of the grid index.  By default a share ``guide_bias`` of the
samples is drawn about a geometric guide (:mod:`rksp.planner.rkp.guide`, a
taut grid path through the free space, computed at the start of each search
and counted in its time) just ahead of how far along it the tree has come
(:class:`~rksp.planner.rkp.sampler.GuidedSampler`); the edges are flown and
checked as ever.  Steering is deterministic, so a vertex once
steered at a goal target is not steered at it again.  A new vertex within
``goal_connect`` m of the goal also steers straight at it, and so does each
vertex that steer gives, up to ``goal_chain`` edges while each comes nearer
(RRT-Connect's greedy extension): in dense clutter the tree's vertices near
the goal used to pass it at the wrong depth (a 10 m ball; a depth change
within the pitch limit takes ~5 m of run per metre) and wait for a goal
sample to pick them, one at a time.  On ``clutter-10000`` (10 seeds, guided)
the median time to the first path went from 0.83 to 0.61 s and the slowest
from 12.5 to 2.9 s.

The planner is assembled from OMPL-style parts, each defaulting to the
problem's own: the :class:`Start` (a closed-loop state and its absolute
time), the :class:`~rksp.planner.core.problem.Goal`, the sampler and the
edge validity (:class:`~rksp.planner.rkp.motion.MotionValidator`).  LRK's
local trees pass their own parts instead.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.outcome import PlanStatus
from rksp.planner.core.problem import Goal, PlanningProblem
from rksp.planner.core.trajectory import PathFigures, Waypoints, concatenate
from rksp.planner.rkp.guide import guide_path
from rksp.planner.rkp.motion import MotionValidator
from rksp.planner.rkp.result import RKPProgress, RKPResult, RKPStats, StopReason
from rksp.planner.rkp.run import Run, run_along, sparse_waypoints
from rksp.planner.rkp.sampler import GoalTarget, GuidedSampler, Sampler
from rksp.planner.rkp.steer import Steer
from rksp.planner.rkp.tree import Tree

#: s between two progress reports of a growing tree
PROGRESS_PERIOD = 0.5


@dataclass(frozen=True)
class RKPSettings:
    """Planner settings; lengths in m, angles in rad (the time budget is the caller's
    :class:`~rksp.planner.core.deadline.Deadline`)."""

    seed: int = 0
    max_iterations: int = 50_000
    step: float = 40.0              # the paper's Delta q (m)
    goal_bias: float = 0.1          # probability of sampling the goal (default sampler)
    heading_weight: float = 10.0    # m of metric per rad of turn towards the sample
    neighbours: int = 8             # candidates ranked by the full metric
    goal_connect: float = 150.0     # m: a new vertex this near the goal also steers to it
    goal_chain: int = 3             # greedy edges to the goal from such a vertex, at most
    guide_bias: float = 0.5         # share of non-goal samples about the guide (0: no guide)
    guide_run: bool = True          # first fly the guide greedily (planner.rkp.run)


@dataclass(frozen=True)
class Start:
    """Where the tree grows from: a closed-loop simulator state (19) and its absolute
    time (s); the problem's start has its actuators trimmed and time 0."""

    closed_loop: np.ndarray
    t: float = 0.0


def _wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


class RKPlanner:
    """Grow a kinodynamic tree from the start until an edge enters the goal.

    Parameters
    ----------
    problem : the planning problem (vehicle, obstacles, bounds, start, goal).
    settings : tree settings (seed, iteration cap, step ...).
    sim : the closed-loop simulator to steer with (one is built if None).
    start, goal, sampler, motion : the parts, each defaulting to the problem's own
        (its start with trimmed actuators at t = 0, its goal ball, goal-biased uniform
        sampling in its bounds, guided by a grid path to the goal when
        ``settings.guide_bias`` > 0, its static validity checker).
    """

    def __init__(self, problem: PlanningProblem, settings: RKPSettings | None = None,
                 sim: ClosedLoopSimulator | None = None, *, start: Start | None = None,
                 goal: Goal | None = None, sampler: Sampler | None = None,
                 motion: MotionValidator | None = None) -> None:
        self.problem = problem
        self.settings = settings or RKPSettings()
        self.sim = sim or ClosedLoopSimulator(problem.vehicle, current=problem.current)
        if self.sim.params != problem.vehicle or self.sim.current != problem.current:
            raise ValueError("the simulator must fly the problem's vehicle (its planning speed)"
                             " in the problem's current")
        self.start = start or Start(self.sim.initial_state(problem.start_state))
        self.goal = goal or problem.goal
        self._sampler = sampler
        self.steer = Steer(self.sim, motion or MotionValidator(problem.checker),
                           self.settings.step, self.goal)

    def _nearest(self, tree: Tree, target: np.ndarray,
                 skip: set[int] | None = None) -> int | None:
        """The vertex minimising the metric towards ``target``, among the grid index's
        nearest candidates not in ``skip`` (None when all are skipped)."""
        best, best_cost = None, math.inf
        for i in tree.index.near(target, self.settings.neighbours):
            if skip is not None and int(i) in skip:
                continue
            delta = target - tree.position(int(i))
            turn = abs(_wrap(math.atan2(delta[1], delta[0]) - tree.heading(int(i))))
            cost = float(np.linalg.norm(delta)) + self.settings.heading_weight * turn
            if cost < best_cost:
                best, best_cost = int(i), cost
        return best

    def _new_sampler(self) -> tuple[Sampler, float | None]:
        """The sampler a search starts with: the one given, or the problem's (guided when
        ``guide_bias`` > 0 and its grid has a way to the goal); the guide's length (m)."""
        if self._sampler is not None:
            return self._sampler, None
        sc, s, known = self.problem.scenario, self.settings, self.problem.checker
        guide = None if s.guide_bias <= 0.0 else guide_path(
            known.bounds_min, known.bounds_max, known.obstacles, known.clearance,
            self.start.closed_loop[:3], self.goal.position)
        if guide is None:
            return Sampler(sc.bounds_min, sc.bounds_max, self.goal, s.goal_bias), None
        room = np.maximum(known.distances(guide.points), 0.0) - known.clearance
        return (GuidedSampler(sc.bounds_min, sc.bounds_max, self.goal, guide, room,
                              s.goal_bias, s.guide_bias), round(guide.length, 1))

    def _stop(self, deadline: Deadline, iteration: int) -> StopReason | None:
        """The termination condition: the iteration cap, then the deadline."""
        if iteration >= self.settings.max_iterations:
            return StopReason.ITERATION_CAP
        if deadline.expired():
            return StopReason.TIME_BUDGET
        return None

    def solve(self, deadline: Deadline,
              progress: Callable[[RKPProgress], None] | None = None) -> RKPResult:
        """Grow the tree until the goal is reached or ``deadline`` passes; the outcome is a
        status, never an exception.  ``progress`` is told the tree's growth every
        ``PROGRESS_PERIOD`` s, and once more when it stops."""
        s = self.settings
        started = time.perf_counter()
        reported = started
        sampler, guide_m = self._new_sampler()
        run = self._run(sampler, deadline)
        if run is not None and (reached := run[1].reached) is not None:
            tree, got = run
            elapsed = time.perf_counter() - started
            gap = float(np.linalg.norm(tree.position(reached) - self.goal.position))
            if progress is not None:
                progress(RKPProgress(got.steers, len(tree), round(gap, 3), round(elapsed, 3)))
            return self._result(tree, reached, gap, got.steers, StopReason.GOAL_REACHED,
                                elapsed, guide_m, got)
        rng = np.random.Generator(np.random.MT19937(s.seed))
        tree = Tree(np.asarray(self.start.closed_loop, dtype=float), cell=s.step)
        goal = self.goal.position
        best, best_distance = 0, float(np.linalg.norm(tree.position(0) - goal))
        # steering is deterministic: a vertex already steered to a goal target is
        # not steered to it again
        steered: dict[GoalTarget, set[int]] = {target: set() for target in GoalTarget}
        iteration, reached, stop = 0, False, None
        while not reached:
            stop = self._stop(deadline, iteration)
            if stop:
                break
            iteration += 1
            if progress is not None and time.perf_counter() - reported >= PROGRESS_PERIOD:
                reported = time.perf_counter()
                progress(RKPProgress(iteration, len(tree), round(best_distance, 3),
                                     round(reported - started, 3)))
            sample = sampler.sample(rng)
            target, kind = sample.point, sample.goal_target
            parent = self._nearest(tree, target, None if kind is None else steered[kind])
            if parent is None:
                continue
            if kind is not None:
                steered[kind].add(parent)
            grown = [self._extend(tree, parent, target)]
            if not grown[0][1]:
                grown += self._connect(tree, grown[0][0], steered[GoalTarget.CENTRE])
            reached = grown[-1][1]
            for vertex, inside in grown:
                if vertex is None:
                    continue
                sampler.observe(tree.position(vertex))
                distance = float(np.linalg.norm(tree.position(vertex) - goal))
                if inside or distance < best_distance:
                    best, best_distance = vertex, distance
        elapsed = time.perf_counter() - started
        if progress is not None:          # the tree as it ended (a quick one had no report)
            progress(RKPProgress(iteration, len(tree), round(best_distance, 3),
                                 round(elapsed, 3)))
        return self._result(tree, best, best_distance, iteration,
                            stop or StopReason.GOAL_REACHED, elapsed, guide_m,
                            None if run is None else run[1])

    def _run(self, sampler: Sampler, deadline: Deadline) -> tuple[Tree, Run] | None:
        """The run along the guide (:mod:`rksp.planner.rkp.run`) on a tree of its own,
        when the sampler has a guide and ``guide_run`` is set (None otherwise)."""
        if not self.settings.guide_run or not isinstance(sampler, GuidedSampler):
            return None
        tree = Tree(np.asarray(self.start.closed_loop, dtype=float), cell=self.settings.step)
        return tree, run_along(self.steer, tree, sampler.guide, self.settings.goal_connect,
                               deadline, self.start.t)

    def _connect(self, tree: Tree, vertex: int | None, steered: set[int]
                 ) -> list[tuple[int | None, bool]]:
        """From a new ``vertex`` within ``goal_connect`` m of the goal, up to
        ``goal_chain`` edges straight at its centre, each from the last one's end while
        it came nearer and did not enter (the vertices steered are added to
        ``steered``): what each edge gave, as :meth:`_extend` says."""
        s, goal = self.settings, self.goal.position
        grown: list[tuple[int | None, bool]] = []
        if vertex is None or s.goal_connect <= 0.0:
            return grown
        gap = float(np.linalg.norm(tree.position(vertex) - goal))
        for _ in range(s.goal_chain):
            if gap > s.goal_connect or vertex in steered:
                break
            steered.add(vertex)
            grown.append(self._extend(tree, vertex, goal))
            child, inside = grown[-1]
            if child is None or inside:
                break
            nearer = float(np.linalg.norm(tree.position(child) - goal))
            if nearer >= gap:
                break
            vertex, gap = child, nearer
        return grown

    def _extend(self, tree: Tree, parent: int, target: np.ndarray
                ) -> tuple[int | None, bool]:
        """Steer from ``parent`` towards ``target``: the new vertex (None if no edge
        could be grown) and whether it is in the goal."""
        grown = self.steer(tree.closed_loop[parent], target, self.start.t + tree.time[parent])
        if grown.edge is None:
            return None, False
        duration = self.sim.dt * len(grown.edge.controls)
        return tree.add(parent, grown.edge, duration), grown.reached_goal

    def _result(self, tree: Tree, best: int, best_distance: float, iterations: int,
                stop: StopReason, elapsed: float, guide_m: float | None,
                run: Run | None = None) -> RKPResult:
        """The result from vertex ``best`` of ``tree`` (from a ``run`` that reached the
        goal when ``run.reached`` is ``best``: its waypoints are then sparse)."""
        edges = tuple(e.states[:, :3] for e in tree.edges if e is not None)
        from_run = run is not None and run.reached == best

        def stats(path: PathFigures | None) -> RKPStats:
            return RKPStats(self.settings.seed, self.settings.step, len(tree), iterations,
                            round(elapsed, 4), stop, round(best_distance, 3), path,
                            guide_m=guide_m, run_steers=0 if run is None else run.steers,
                            run_reached=from_run)

        if best == 0:
            return RKPResult(PlanStatus.TIMEOUT,
                             f"no edge could be grown from the start ({stop.value})",
                             None, None, stats(None), edges)
        branch = tree.branch(best)
        pieces = [(e.states, e.controls) for e in (tree.edges[i] for i in branch[1:])
                  if e is not None]
        trajectory = concatenate(pieces, self.sim.dt)
        branch = sparse_waypoints(branch) if from_run else branch
        figures = stats(PathFigures.of(trajectory, len(branch)))
        waypoints = Waypoints(np.array([tree.position(i) for i in branch]),
                              np.array([tree.heading(i) for i in branch]),
                              np.array([tree.time[i] for i in branch]),
                              np.array([tree.closed_loop[i] for i in branch]))
        if stop is StopReason.GOAL_REACHED:
            return RKPResult(PlanStatus.EXACT, "goal reached", trajectory, waypoints, figures,
                             edges)
        return RKPResult(PlanStatus.APPROXIMATE,
                         f"goal not reached ({stop.value}): closest approach"
                         f" {best_distance:.1f} m from the goal centre", trajectory, waypoints,
                         figures, edges)
