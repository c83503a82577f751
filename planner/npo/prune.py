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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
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

    def stage1(self, path: PrunedPath) -> PrunedPath:
        """Heading-ray shortcuts (Figure 5 of the seed)."""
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
                shorter = self._shortcut(path, i, j)
                if shorter is not None:
                    path = shorter
                    break
            i += 1
        return path

    def stage2(self, path: PrunedPath) -> PrunedPath:
        """Large-step shortcuts to forward local goals (Figure 6 of the seed)."""
        i = 0
        while i < len(path.waypoints) - 2:
            last = len(path.waypoints) - 1
            jumps = range(last, i + 1, -1)
            for j in jumps:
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
        return path
