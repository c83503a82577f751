"""The quality reference: the shortest collision-free geometric path with clearance.

Grid A* (:mod:`bench.harness.grid_search`, 26-connected, cells of ``cell`` m over the
working box, obstacles inflated as :mod:`bench.harness.occupancy` says) from the start
to the goal's centre, then shortened: a line-of-sight pass (from each kept vertex, on
along the grid path while the straight segment stays valid), then passes that pull
each vertex towards its neighbours' chord as far as its segments stay valid and drop
every vertex its neighbours see past, with midpoints added between passes (the string
drawn taut).  Every segment is checked exactly (:mod:`bench.harness.segments`: FCL
capsules of the scenario's clearance inside the working box, as the project's checker
sweeps them).  The polyline ends where it enters the goal ball, as the planners' paths
do.  The grid path keeps the clearance by construction, so the reference is a valid
path and an upper bound on the true shortest length; on a single pillar it is within
0.5 % of the analytic tangent-arc-tangent length (``tests/bench/test_reference.py``).
It ignores the vehicle's turning radius and pitch limit: a lower bound for any vehicle
path in the same homotopy class, up to that 0.5 %.

The reference duration is its length at the planning speed (the cruise speed every
planner flies): :attr:`Reference.duration_s`.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np

from bench.harness.grid_search import shortest_cells
from bench.harness.occupancy import Grid, occupancy, working_box
from bench.harness.segments import SegmentChecker
from rksp.planner.core.problem import PlanningProblem

#: default cell edge (m) of the reference grid
CELL = 2.5
#: most passes (dropping, then pulling vertices taut) over the shortened polyline
PASSES = 12
#: a pass saving less than this share of the length is the last
TOLERANCE = 1e-4


@dataclass(frozen=True)
class Reference:
    """A reference path: its length to the goal ball (m), the duration at ``speed``
    (m/s), the polyline (K, 3) and how it was found (cell m, extra clearance m, s)."""

    length_m: float
    speed_mps: float
    path: np.ndarray
    cell_m: float
    extra_clearance_m: float
    time_s: float

    @property
    def duration_s(self) -> float:
        """Seconds to fly the reference at the planning speed."""
        return self.length_m / self.speed_mps


def _segment_valid(checker: SegmentChecker, a: np.ndarray, b: np.ndarray) -> bool:
    return checker.valid(a, b)


def _entry(grid: Grid, blocked: np.ndarray, checker: SegmentChecker, point: np.ndarray,
           search: int = 6) -> tuple[int, int, int] | None:
    """The free cell nearest ``point`` that a valid straight segment joins to it."""
    centre = np.asarray(grid.cell_of(point))
    low = np.maximum(centre - search, 0)
    high = np.minimum(centre + search + 1, grid.shape)
    window = blocked[low[0]:high[0], low[1]:high[1], low[2]:high[2]]
    free = np.argwhere(~window) + low
    order = np.argsort(np.linalg.norm(grid.centre(free) - point, axis=1))
    for cell in free[order[:200]]:
        if _segment_valid(checker, point, grid.centre(cell)):
            return int(cell[0]), int(cell[1]), int(cell[2])
    return None


def shorten(points: np.ndarray, checker: SegmentChecker) -> np.ndarray:
    """A polyline through a subset of ``points`` (K, 3), first and last kept, each new
    segment valid for ``checker``."""
    kept, anchor, j = [points[0]], 0, 1
    while j < len(points) - 1:
        if _segment_valid(checker, points[anchor], points[j + 1]):
            j += 1
            continue
        kept.append(points[j])
        anchor, j = j, j + 1
    path = [*kept, points[-1]]
    previous = math.inf
    for _ in range(PASSES):
        _pull(path, checker)
        _drop(path, checker)
        if previous - _length(path) < TOLERANCE * _length(path):
            break
        previous = _length(path)
        # midpoints give the next pass vertices to pull onto the obstacles' outlines
        path = [*(q for a, b in itertools.pairwise(path) for q in (a, 0.5 * (a + b))),
                path[-1]]
    return np.asarray(path)


def _length(path: list[np.ndarray]) -> float:
    return float(sum(np.linalg.norm(b - a) for a, b in itertools.pairwise(path)))


def _drop(path: list[np.ndarray], checker: SegmentChecker) -> None:
    """Drop every interior vertex its neighbours see past."""
    k = 1
    while k < len(path) - 1:
        if _segment_valid(checker, path[k - 1], path[k + 1]):
            del path[k]
        else:
            k += 1


def _pull(path: list[np.ndarray], checker: SegmentChecker, halvings: int = 8) -> None:
    """Move each interior vertex towards the chord of its neighbours, as far as both of
    its segments stay valid (bisection)."""
    for k in range(1, len(path) - 1):
        a, v, b = path[k - 1], path[k], path[k + 1]
        chord = b - a
        foot = a + np.clip((v - a) @ chord / max(chord @ chord, 1e-12), 0.0, 1.0) * chord
        low, high = 0.0, 1.0
        for _ in range(halvings):
            mid = 0.5 * (low + high)
            moved = v + mid * (foot - v)
            if _segment_valid(checker, a, moved) and _segment_valid(checker, moved, b):
                low = mid
            else:
                high = mid
        if low > 0.0:
            path[k] = v + low * (foot - v)


def to_ball(path: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray:
    """``path`` up to where it first enters the ball (the entry point last)."""
    for k in range(1, len(path)):
        a, b = path[k - 1], path[k]
        if np.linalg.norm(b - centre) > radius:
            continue
        d, f = b - a, a - centre
        # |f + s d| = radius, the smaller root in [0, 1]
        qa, qb, qc = d @ d, 2 * f @ d, f @ f - radius**2
        s = 0.0 if qc <= 0 else (-qb - np.sqrt(max(qb * qb - 4 * qa * qc, 0.0))) / (2 * qa)
        return np.vstack([path[:k], a + np.clip(s, 0.0, 1.0) * d])
    return path


def reference_path(problem: PlanningProblem, cell: float = CELL,
                   extra_clearance: float = 0.0) -> Reference | None:
    """The reference of ``problem`` (None when the grid finds no path: no corridor of
    ``clearance + extra_clearance`` m exists at this resolution)."""
    started = time.perf_counter()
    sc = problem.scenario
    grid, blocked = occupancy(sc, cell, extra_clearance)
    checker = SegmentChecker(sc.obstacles, sc.clearance + extra_clearance, *working_box(sc))
    start = _entry(grid, blocked, checker, sc.start_position)
    goal = _entry(grid, blocked, checker, sc.goal_position)
    if start is None or goal is None:
        return None
    cells = shortest_cells(blocked, tuple(grid.spacing), start, goal)
    if cells is None:
        return None
    points = np.vstack([sc.start_position, grid.centre(cells), sc.goal_position])
    path = to_ball(shorten(points, checker), sc.goal_position, sc.goal_radius)
    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    return Reference(round(length, 3), problem.vehicle.cruise_speed, path, cell,
                     extra_clearance, round(time.perf_counter() - started, 3))
