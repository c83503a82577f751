"""RKP: the randomized kinodynamic planner (Algorithm 1 of the seed paper).

A kinodynamic RRT whose edges are closed-loop simulations of the 6-DOF
vehicle (:class:`rksp.planner.rkp.steer.Steer`).  Random states are drawn with a
Mersenne Twister (``numpy.random.MT19937``, the paper's RNG), uniformly in
the bounds with a goal bias; the nearest vertex minimises the Euclidean
distance (lambda = 2) plus ``heading_weight`` times the turn the vertex
would need towards the sample, over the ``neighbours`` nearest vertices of
the grid index.  Given ``hints`` (points a path likely passes, e.g. LRK's
detour points beside a conflict), a share ``hint_bias`` of the samples is
drawn around them (normal, ``hint_spread`` m); without hints the sample
sequence is the plain one.  Steering is deterministic, so a vertex once
steered at a goal target is not steered at it again; with ``goal_connect``
> 0 (LRK's local trees) a new vertex that near the goal also steers
straight at it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.planner.core.deadline import Termination
from rksp.planner.core.moving import MovingObstacle
from rksp.planner.core.outcome import PlanStatus
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.trajectory import PlanResult, Waypoints, concatenate
from rksp.planner.rkp.steer import Steer
from rksp.planner.rkp.tree import Tree


@dataclass(frozen=True)
class RKPSettings:
    """Planner settings; lengths in m, times in s, angles in rad."""

    seed: int = 0
    time_budget: float = 30.0
    max_iterations: int = 50_000
    step: float = 40.0              # the paper's Delta q (m)
    goal_bias: float = 0.1          # probability of sampling the goal centre
    heading_weight: float = 10.0    # m of metric per rad of turn towards the sample
    neighbours: int = 8             # candidates ranked by the full metric
    hint_bias: float = 0.15         # probability of sampling near a hint (when given)
    hint_spread: float = 5.0        # m, standard deviation of a hint sample
    goal_connect: float = 0.0       # m: a new vertex this near the goal also steers to it


#: m before a headed goal that half of the goal samples aim at
APPROACH = 40.0


def _wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


class RKPlanner:
    """Grow a kinodynamic tree from the start until an edge enters the goal ball."""

    def __init__(self, problem: PlanningProblem, settings: RKPSettings | None = None,
                 sim: ClosedLoopSimulator | None = None, root: np.ndarray | None = None,
                 goal_heading: float | None = None, t_root: float = 0.0,
                 moving: Sequence[MovingObstacle] = (),
                 hints: np.ndarray | None = None) -> None:
        """``root``: the closed-loop state (19) to grow from, when the vehicle is already
        under way (local re-planning); default: the problem's start, actuators trimmed.
        ``goal_heading`` (rad): the goal also requires this heading (+-0.8 rad); goal
        samples then aim at an approach point ``APPROACH`` m before the goal.
        ``t_root`` (s): the root's absolute time; ``moving``: obstacles to avoid in
        space-time; ``hints`` (k, 3) m: points to bias the sampling towards."""
        self.t_root = t_root
        self.hints = None if hints is None or len(hints) == 0 else np.asarray(hints, float)
        self.goal_heading = goal_heading
        self.problem = problem
        self.root = root
        self.settings = settings or RKPSettings()
        self.sim = sim or ClosedLoopSimulator(problem.vehicle)
        self.steer = Steer(self.sim, problem.checker, self.settings.step, problem.goal,
                           problem.goal_radius, goal_heading=goal_heading, moving=moving)

    def _sample(self, rng: np.random.Generator) -> tuple[np.ndarray, int | None]:
        """A random target, and which goal target it is (0 the goal, 1 the approach
        point), None for other samples."""
        sc = self.problem.scenario
        if rng.random() < self.settings.goal_bias:
            if self.goal_heading is not None and rng.random() < 0.5:
                back = APPROACH * np.array([math.cos(self.goal_heading),
                                            math.sin(self.goal_heading), 0.0])
                return sc.goal_position - back, 1
            return sc.goal_position.copy(), 0
        if self.hints is not None and rng.random() < self.settings.hint_bias:
            centre = self.hints[rng.integers(len(self.hints))]
            return centre + rng.normal(0.0, self.settings.hint_spread, 3), None
        return rng.uniform(sc.bounds_min, sc.bounds_max), None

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

    def solve(self) -> PlanResult:
        """Plan; the outcome is a status, never an exception."""
        s = self.settings
        rng = np.random.Generator(np.random.MT19937(s.seed))
        termination = Termination(s.time_budget, s.max_iterations)
        root = self.root if self.root is not None else self.sim.initial_state(
            self.problem.start_state)
        tree = Tree(np.asarray(root, dtype=float), cell=s.step)
        goal = self.problem.goal
        best, best_distance = 0, float(np.linalg.norm(tree.position(0) - goal))
        # steering is deterministic: a vertex already steered to a goal target is
        # not steered to it again
        steered: tuple[set[int], set[int]] = (set(), set())
        iteration, reached, stop = 0, False, None
        while not reached:
            stop = termination.reason(iteration)
            if stop:
                break
            iteration += 1
            target, kind = self._sample(rng)
            parent = self._nearest(tree, target, None if kind is None else steered[kind])
            if parent is None:
                continue
            if kind is not None:
                steered[kind].add(parent)
            grown = [self._extend(tree, parent, target)]
            child, reached = grown[0]
            if (s.goal_connect > 0.0 and child is not None and not reached
                    and np.linalg.norm(tree.position(child) - goal) <= s.goal_connect):
                steered[0].add(child)
                grown.append(self._extend(tree, child, goal))
                reached = grown[-1][1]
            for vertex, inside in grown:
                if vertex is None:
                    continue
                distance = float(np.linalg.norm(tree.position(vertex) - goal))
                if inside or distance < best_distance:
                    best, best_distance = vertex, distance
        return self._result(tree, best, best_distance, reached, iteration, stop,
                            termination.elapsed())

    def _extend(self, tree: Tree, parent: int, target: np.ndarray
                ) -> tuple[int | None, bool]:
        """Steer from ``parent`` towards ``target``: the new vertex (None if no edge
        could be grown) and whether it is in the goal."""
        grown = self.steer(tree.closed_loop[parent], target, self.t_root + tree.time[parent])
        if grown.edge is None:
            return None, False
        duration = self.sim.dt * len(grown.edge.controls)
        return tree.add(parent, grown.edge, duration), grown.reached_goal

    def _result(self, tree: Tree, best: int, best_distance: float, reached: bool,
                iterations: int, stop: str | None, elapsed: float) -> PlanResult:
        stats = {
            "planner": "RKP", "seed": self.settings.seed, "step_m": self.settings.step,
            "offspring_vertices": len(tree), "iterations": iterations,
            "planning_time_s": round(elapsed, 4), "termination": stop or "goal_reached",
            "best_distance_to_goal_m": round(best_distance, 3),
        }
        edges = tuple(e.states[:, :3] for e in tree.edges if e is not None)
        if best == 0:
            return PlanResult(PlanStatus.TIMEOUT,
                              f"no edge could be grown from the start ({stop})",
                              stats=stats, tree_edges=edges)
        branch = tree.branch(best)
        pieces = [(e.states, e.controls) for e in (tree.edges[i] for i in branch[1:])
                  if e is not None]
        trajectory = concatenate(pieces, self.sim.dt)
        waypoints = Waypoints(np.array([tree.position(i) for i in branch]),
                              np.array([tree.heading(i) for i in branch]),
                              np.array([tree.time[i] for i in branch]),
                              np.array([tree.closed_loop[i] for i in branch]))
        stats.update(path_length_m=round(trajectory.length, 3),
                     duration_s=round(trajectory.duration, 3), waypoints=len(branch))
        if reached:
            return PlanResult(PlanStatus.EXACT, "goal reached", trajectory, waypoints,
                              stats, edges)
        return PlanResult(PlanStatus.APPROXIMATE,
                          f"goal not reached ({stop}): closest approach {best_distance:.1f} m"
                          f" from the goal centre", trajectory, waypoints, stats, edges)
