"""Shifted routes beside a conflict: the plan's own path, moved aside where it meets it.

A route for the autopilot's detour (:mod:`rksp.planner.lrk.detour`): from the
detour's first sample the plan's path is shifted smoothly aside, horizontally
(square to the plan's heading, either side) or vertically, by ``offset`` m; the
shift holds from ``SHIFT_HOLD`` m of path before CP1 to as far past CP2 and then
eases back onto the path.  The shape follows the plan's own bends (earlier
detours included), as a Frenet-frame lattice of lateral offsets does, so a
vehicle passing a chain of obstacles keeps the side it has.  Each ramp is a
half cosine long enough for the vehicle's turn radius (horizontal shifts) or
its pitch limit (vertical ones).  A route counts only if its points keep
``CHORD_ALLOWANCE`` m more than the clearance from every known obstacle, and up
to ``SHIFT_MARGIN`` m more again in proportion to their shift, and stay in
bounds, so the line-of-sight flight that cuts its corners keeps clear too.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from rksp.dynamics.state import PSI
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import ValidityChecker
from rksp.planner.lrk.conflict import arc_length

#: m, horizontal shifts tried (each side), smallest first
HORIZONTAL_SHIFTS = (10.0, 13.0, 16.0, 20.0, 24.0, 29.0, 34.0, 40.0, 46.0, 53.0, 60.0)
#: m, vertical shifts tried (up and down)
VERTICAL_SHIFTS = (8.0, 14.0, 20.0)
SHIFT_HOLD = 12.0        # m of path before CP1 and after CP2 over which the shift holds
SHIFT_MARGIN = 3.0       # m beyond the clearance that a route's polyline keeps
SHIFT_SPACING = 15.0     # m of path between a route's waypoints
SHIFT_CHECK = 4.0        # m of path between the points of the polyline that is checked
SHIFT_TAIL = 45.0        # m of unshifted path after the ramp back, before the route ends
CHORD_ALLOWANCE = 0.5    # m a polyline between checked points may come nearer than they
RAMP_MIN = 30.0          # m, shortest ramp
PITCH_SLOPE = 0.15       # the steepest slope (rise over run) of a vertical ramp


@dataclass(frozen=True)
class Route:
    """A detour's route: its waypoints (k, 3) m after the first one, the plan sample it
    ends on, its length (m) and its (largest) shift (m) along ``axis``: "side" or
    "depth" for a shifted route, "lattice" for the lattice route."""

    waypoints: np.ndarray
    end: int
    length: float
    offset: float
    axis: str


def _ramp_length(offset: float, axis: str, turn_radius: float) -> float:
    """m of path over which a half-cosine ramp of ``offset`` m stays within the turn
    radius (a side shift's peak curvature ~ pi^2 d / 2 L^2) or the pitch slope (a
    vertical one's peak slope is pi d / 2 L)."""
    if axis == "side":
        return max(RAMP_MIN, math.pi * math.sqrt(abs(offset) * turn_radius / 2.0))
    return max(RAMP_MIN, math.pi * abs(offset) / (2.0 * PITCH_SLOPE))


def _profile(s: np.ndarray, rise: tuple[float, float], fall: tuple[float, float]
             ) -> np.ndarray:
    """Shift factor 0..1 at path positions ``s`` (m): half-cosine up over ``rise``, 1,
    half-cosine down over ``fall``."""
    up = np.clip((s - rise[0]) / max(rise[1] - rise[0], 1e-9), 0.0, 1.0)
    down = np.clip((fall[1] - s) / max(fall[1] - fall[0], 1e-9), 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * np.minimum(up, down)))


def _clear(checker: ValidityChecker, points: np.ndarray, factor: np.ndarray) -> bool:
    """The points are in bounds and farther from every obstacle than the clearance plus
    ``CHORD_ALLOWANCE`` plus ``SHIFT_MARGIN`` times their shift factor; the most shifted
    points are asked first (beside the conflict, where a route fails if it does).  The
    allowance holds on the unshifted parts too: without it there, ``bench.detour`` gave
    63 detours of 70 and p95 0.81 s instead of 67 and 67 ms (two runs each)."""
    if not checker.in_bounds(points).all():
        return False
    need = checker.clearance + SHIFT_MARGIN * factor + CHORD_ALLOWANCE
    return all(checker.distance(points[i]) > need[i] for i in np.argsort(-factor, kind="stable"))


def _candidate(plan: Trajectory, start: int, arc: np.ndarray, span: tuple[float, float],
               direction: np.ndarray, offset: float, ramp: float
               ) -> tuple[np.ndarray, np.ndarray, int] | None:
    """A shifted path from sample ``start``: its positions (n, 3) m, shift factors (n,)
    and last index into ``arc``; None when there is no room to shift and come back."""
    s1, s2 = span
    rise = (max(s1 - ramp, min(SHIFT_SPACING, s1 - RAMP_MIN)), s1)
    fall = (s2, s2 + ramp)
    last = int(np.searchsorted(arc, fall[1] + SHIFT_TAIL))
    if last >= len(arc) or rise[0] < 0.0:
        return None
    factor = _profile(arc[:last + 1], rise, fall)
    path = plan.states[start:start + last + 1, :3] + offset * factor[:, None] * (
        direction[:last + 1])
    return path, factor, last


def shifted_routes(plan: Trajectory, start: int, cp1: int, cp2: int,
                   checker: ValidityChecker, turn_radius: float) -> Iterator[Route]:
    """The routes (module docstring) from sample ``start`` that keep clear, shortest
    first (each checked only when the shorter ones are done with); ``checker`` holds the
    obstacles, clearance and bounds."""
    arc = arc_length(plan.states[start:, :3])
    span = (arc[cp1 - start] - SHIFT_HOLD, arc[cp2 - start] + SHIFT_HOLD)
    heading = plan.states[start:, PSI]
    side = np.column_stack([-np.sin(heading), np.cos(heading), np.zeros_like(heading)])
    up = np.tile([0.0, 0.0, 1.0], (len(arc), 1))
    shifts = [(sign * d, "side") for d in HORIZONTAL_SHIFTS for sign in (1.0, -1.0)]
    shifts += [(sign * d, "depth") for d in VERTICAL_SHIFTS for sign in (-1.0, 1.0)]
    candidates = []
    for offset, axis in shifts:
        found = _candidate(plan, start, arc, span, side if axis == "side" else up, offset,
                           _ramp_length(offset, axis, turn_radius))
        if found is not None:
            path, factor, last = found
            length = float(np.linalg.norm(np.diff(path[::10], axis=0), axis=1).sum())
            candidates.append((length, offset, axis, path, factor, last))
    for length, offset, axis, path, factor, last in sorted(candidates, key=lambda c: c[0]):
        at = np.r_[np.searchsorted(arc, np.arange(0.0, arc[last], SHIFT_CHECK)), last]
        if _clear(checker, path[at], factor[at]):
            marks = np.searchsorted(arc, np.arange(SHIFT_SPACING, arc[last] - SHIFT_SPACING,
                                                   SHIFT_SPACING))
            yield Route(path[marks], start + last, length, offset, axis)
