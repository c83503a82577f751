"""NPO stages 1 and 2: heuristic pruning of the RKP path (section 3.2 of the seed).

The path is a list of waypoints (the RKP tree vertices along it) flown by
the closed-loop vehicle with line-of-sight guidance
(:class:`rksp.planner.npo.follow.WaypointFollower`).  Pruning removes waypoints; a
removal is kept only if the re-flown path is valid (clearance, bounds,
pitch), still enters the goal ball, and is shorter in time.  Every
shortcut is therefore produced by the same closed-loop simulation, so the
pruned path stays flyable.

- Stage 1: at waypoint A, the heading ray hits the path further on at C,
  where the path has A's heading (within ``heading_tolerance``): fly A -> C
  directly.
- Stage 2: from each waypoint, try far "optimisation local goals" first
  (large steps), accepting a shortcut whose arrival heading at the local
  goal matches the original path's heading there.

:func:`prune` runs both from the RKP path within the request's deadline:
checked between shortcut attempts, once it has passed pruning stops with
the best path so far (``PruneStats.cut_short``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.trajectory import PathFigures, Trajectory, Waypoints
from rksp.planner.npo.follow import Flight, WaypointFollower


@dataclass(frozen=True)
class PrunedPath:
    """A flown waypoint path: ``waypoints`` (K, 3) including the start, their
    headings, and the flight through ``waypoints[1:]`` into the goal."""

    waypoints: np.ndarray
    headings: np.ndarray
    flight: Flight

    @property
    def steps(self) -> int:
        """Control steps of the flight."""
        return self.flight.steps


def _angle(a: float, b: float) -> float:
    return abs(math.atan2(math.sin(a - b), math.cos(a - b)))


class Pruner:
    """Stage 1 and stage 2 pruning over one follower."""

    def __init__(self, follower: WaypointFollower, s0: np.ndarray,
                 heading_tolerance: float = math.radians(10.0),
                 arrival_tolerance: float = math.radians(20.0)) -> None:
        self.follower = follower
        self.s0 = s0
        self.heading_tolerance = heading_tolerance
        self.arrival_tolerance = arrival_tolerance

    def baseline(self, waypoints: np.ndarray, headings: np.ndarray) -> PrunedPath | None:
        """The unpruned waypoint list, flown; None if it cannot be flown validly."""
        flight = self.follower.fly(self.s0, waypoints[1:])
        return None if flight is None else PrunedPath(waypoints, headings, flight)

    @staticmethod
    def from_tree_path(waypoints: np.ndarray, headings: np.ndarray, closed_loop: np.ndarray,
                       indices: np.ndarray, states: np.ndarray,
                       controls: np.ndarray) -> PrunedPath:
        """The RKP path itself as the starting point (when the follower cannot fly the
        unpruned waypoints): vertex states and sample indices are the captures."""
        captures = (*closed_loop[1:], closed_loop[-1])
        capture_index = (*(int(i) for i in indices[1:]), int(indices[-1]))
        return PrunedPath(waypoints, headings, Flight(states, controls, captures, capture_index))

    def _shortcut(self, path: PrunedPath, i: int, j: int) -> PrunedPath | None:
        """``path`` with waypoints i+1 .. j-1 removed, re-flown from waypoint i."""
        start = self.s0 if i == 0 else path.flight.captures[i - 1]
        prefix = 0 if i == 0 else path.flight.capture_index[i - 1]
        rest = self.follower.fly(start, path.waypoints[j:], max_steps=path.steps - prefix - 1)
        if rest is None or prefix + rest.steps >= path.steps:
            return None
        f = path.flight
        states = np.vstack([f.states[:prefix + 1], rest.states[1:]])
        controls = np.vstack([f.controls[:prefix], rest.controls])
        captures = f.captures[:i] + rest.captures
        indices = f.capture_index[:i] + tuple(prefix + k for k in rest.capture_index)
        waypoints = np.vstack([path.waypoints[:i + 1], path.waypoints[j:]])
        headings = np.concatenate([path.headings[:i + 1], path.headings[j:]])
        return PrunedPath(waypoints, headings, Flight(states, controls, captures, indices))

    def stage1(self, path: PrunedPath, deadline: Deadline | None = None
               ) -> tuple[PrunedPath, bool]:
        """Heading-ray shortcuts (Figure 5 of the seed): the pruned path, and whether
        ``deadline`` (default: none) cut the stage short."""
        deadline = deadline or Deadline.never()
        i = 0
        while i < len(path.waypoints) - 2:
            here, psi = path.waypoints[i], path.headings[i]
            candidates = []
            for j in range(len(path.waypoints) - 1, i + 1, -1):
                delta = path.waypoints[j] - here
                bearing = math.atan2(delta[1], delta[0])
                if (_angle(bearing, psi) < self.heading_tolerance
                        and _angle(path.headings[j], psi) < self.heading_tolerance):
                    candidates.append(j)
            for j in candidates:
                if deadline.expired():
                    return path, True
                shorter = self._shortcut(path, i, j)
                if shorter is not None:
                    path = shorter
                    break
            i += 1
        return path, False

    def stage2(self, path: PrunedPath, deadline: Deadline | None = None
               ) -> tuple[PrunedPath, bool]:
        """Large-step shortcuts to forward local goals (Figure 6 of the seed): the pruned
        path, and whether ``deadline`` (default: none) cut the stage short."""
        deadline = deadline or Deadline.never()
        i = 0
        while i < len(path.waypoints) - 2:
            last = len(path.waypoints) - 1
            for j in range(last, i + 1, -1):
                if deadline.expired():
                    return path, True
                shorter = self._shortcut(path, i, j)
                if shorter is None:
                    continue
                capture = shorter.flight.captures[i] if i < len(shorter.flight.captures) else None
                arrival_ok = (j == last or capture is None
                              or _angle(float(capture[5]), path.headings[j])
                              < self.arrival_tolerance)
                if arrival_ok:
                    path = shorter
                    break
            i += 1
        return path, False


@dataclass(frozen=True)
class PruneStats:
    """Figures of a pruning: what it ``started_from``, the path ``before`` and after each
    stage (``stage2`` None when the deadline passed during stage 1), its wall time (s),
    and whether the deadline cut it short (a flight or shortcut attempt skipped)."""

    started_from: str
    before: PathFigures
    stage1: PathFigures
    stage2: PathFigures | None
    time_s: float
    cut_short: bool


def _figures(path: PrunedPath, dt: float) -> PathFigures:
    """Duration (s), length (m) and waypoint count of a flown path (control step ``dt`` s)."""
    length = float(np.linalg.norm(np.diff(path.flight.states[:, :3], axis=0), axis=1).sum())
    return PathFigures(round(path.steps * dt, 3), round(length, 3), len(path.waypoints))


def _starting_path(pruner: Pruner, dt: float, rkp: Trajectory, waypoints: Waypoints,
                   deadline: Deadline) -> tuple[PrunedPath, str, bool]:
    """The RKP waypoints flown anew by the follower when that is no slower, else the RKP
    trajectory as it is; and whether the follower's flight was skipped because the
    deadline had passed."""
    skipped = deadline.expired() and waypoints.closed_loop is not None
    if not skipped:
        path = pruner.baseline(waypoints.positions, waypoints.headings)
        if path is not None and path.steps <= len(rkp.t) - 1:
            return path, "waypoints flown by the follower", False
    if waypoints.closed_loop is None:
        raise ValueError("pruning the RKP path needs its vertex states")
    indices = np.round(waypoints.times / dt).astype(int)
    path = Pruner.from_tree_path(waypoints.positions, waypoints.headings, waypoints.closed_loop,
                                 indices, rkp.states, rkp.controls[:-1])
    return path, "the RKP trajectory", skipped


def prune(problem: PlanningProblem, rkp: Trajectory, waypoints: Waypoints, deadline: Deadline
          ) -> tuple[PrunedPath, PruneStats]:
    """Stages 1 and 2 from the RKP path ``rkp`` through ``waypoints`` (the tree vertices),
    within ``deadline``: the pruned path and its figures."""
    sim = ClosedLoopSimulator(problem.vehicle, guidance="los", current=problem.current)
    pruner = Pruner(WaypointFollower(sim, problem.checker, problem.goal),
                    sim.initial_state(problem.start_state))
    started = time.perf_counter()
    path, started_from, skipped = _starting_path(pruner, sim.dt, rkp, waypoints, deadline)
    stage1, cut_short = pruner.stage1(path, deadline)
    stage2, cut_short = (None, True) if cut_short else pruner.stage2(stage1, deadline)
    stats = PruneStats(started_from, _figures(path, sim.dt), _figures(stage1, sim.dt),
                       None if stage2 is None else _figures(stage2, sim.dt),
                       round(time.perf_counter() - started, 3), skipped or cut_short)
    return (stage1 if stage2 is None else stage2), stats
