"""Shifted routes beside a conflict: the plan's own path, moved aside where it meets it.

A route for the autopilot's detour (:mod:`rksp.planner.lrk.detour`): the plan's
path is shifted smoothly aside, horizontally (square to the plan's heading,
either side) or vertically, by ``offset`` m; the shift holds from
``SHIFT_HOLD`` m of path before CP1 to as far past CP2 and then eases back onto
the path.  A route leaves the plan at the detour's first sample, or earlier
(down to LS) where its ramp needs the room: a vertical ramp within the pitch
limit takes about 6 m of path per metre of depth.  The shape follows the plan's
own bends (earlier detours included), as a Frenet-frame lattice of lateral
offsets does, so a vehicle passing a chain of obstacles keeps the side it has.
A side shift's ramps are half cosines long enough for the vehicle's turn
radius; a vertical one's are straight at ``DEPTH_SLOPE``, and the
pitch-rate-limited autopilot rounds their corners within a few metres.  A route
counts only if its points keep ``CHORD_ALLOWANCE`` m more than the clearance
from every known obstacle, and up to ``SHIFT_MARGIN`` m more again in
proportion to their shift, and stay in bounds, so the line-of-sight flight
that cuts its corners keeps clear too.  Routes that come within ``BOUND_ROOM``
m of the bounds (just under the surface, say, after going over an obstacle)
are tried after all those that keep more room, shortest first within each
group: the next contact dropped on such a route can leave no way around.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from rksp.dynamics.state import PSI
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import ValidityChecker
from rksp.planner.lrk.conflict import arc_length

#: m, horizontal shifts tried (each side), smallest first
HORIZONTAL_SHIFTS = (10.0, 13.0, 16.0, 20.0, 24.0, 29.0, 34.0, 40.0, 46.0, 53.0, 60.0)
#: m, vertical shifts tried (up and down)
VERTICAL_SHIFTS = (8.0, 11.0, 14.0, 17.0, 20.0, 24.0)
SHIFT_HOLD = 12.0        # m of path before CP1 and after CP2 over which the shift holds
SHIFT_MARGIN = 3.0       # m beyond the clearance that a route's polyline keeps
SHIFT_SPACING = 15.0     # m of path between a route's waypoints
SHIFT_CHECK = 4.0        # m of path between the points of the polyline that is checked
SHIFT_TAIL = 45.0        # m of unshifted path after the ramp back, before the route ends
CHORD_ALLOWANCE = 0.5    # m a polyline between checked points may come nearer than they
RAMP_MIN = 30.0          # m, shortest ramp
DEPTH_SLOPE = 0.17       # slope (rise over run) of a vertical ramp: 9.6 deg, the limit 12
BOUND_ROOM = 5.0         # m from the bounds below which a route is tried last


@dataclass(frozen=True)
class Route:
    """A detour's route: its waypoints (k, 3) m after the first one, the plan samples it
    leaves at and ends on, its length (m) and its (largest) shift (m) along ``axis``:
    "side" or "depth" (a shifted route or a lattice route); ``cramped``: it comes within
    ``BOUND_ROOM`` m of the bounds."""

    waypoints: np.ndarray
    start: int
    end: int
    length: float
    offset: float
    axis: str
    cramped: bool = False


def offset_directions(plan: Trajectory, index: np.ndarray, axis: str) -> np.ndarray:
    """Unit directions (len(index), 3) in which the plan's samples ``index`` are shifted:
    horizontal and square to the heading (``"side"``, positive to its left) or along +z
    (``"depth"``, positive down)."""
    if axis == "side":
        heading = plan.states[index, PSI]
        return np.column_stack([-np.sin(heading), np.cos(heading), np.zeros_like(heading)])
    return np.tile([0.0, 0.0, 1.0], (len(index), 1))


def _ramp_length(offset: float, axis: str, turn_radius: float) -> float:
    """m of path over which a ramp of ``offset`` m stays within the turn radius (a side
    shift's half cosine: peak curvature ~ pi^2 d / 2 L^2) or the slope ``DEPTH_SLOPE``
    (a vertical one's straight ramp)."""
    if axis == "side":
        return max(RAMP_MIN, math.pi * math.sqrt(abs(offset) * turn_radius / 2.0))
    return max(RAMP_MIN, abs(offset) / DEPTH_SLOPE)


def _profile(s: np.ndarray, rise: tuple[float, float], fall: tuple[float, float],
             axis: str) -> np.ndarray:
    """Shift factor 0..1 at path positions ``s`` (m): up over ``rise``, 1, down over
    ``fall``; by half cosines for a side shift, straight for a vertical one."""
    up = np.clip((s - rise[0]) / max(rise[1] - rise[0], 1e-9), 0.0, 1.0)
    down = np.clip((fall[1] - s) / max(fall[1] - fall[0], 1e-9), 0.0, 1.0)
    ramp = np.minimum(up, down)
    return 0.5 * (1.0 - np.cos(np.pi * ramp)) if axis == "side" else ramp


def _clear(checker: ValidityChecker, points: np.ndarray, factor: np.ndarray) -> bool:
    """The points are in bounds and farther from every obstacle than the clearance plus
    ``CHORD_ALLOWANCE`` plus ``SHIFT_MARGIN`` times their shift factor.  The
    allowance holds on the unshifted parts too: without it there, ``bench.detour`` gave
    63 detours of 70 and p95 0.81 s instead of 67 and 67 ms (two runs each)."""
    if not checker.in_bounds(points).all():
        return False
    need = checker.clearance + SHIFT_MARGIN * factor + CHORD_ALLOWANCE
    return bool((checker.distances(points) > need).all())


def _room(checker: ValidityChecker, points: np.ndarray) -> float:
    """m, the least distance of ``points`` (k, 3) to the bounds' faces (negative outside)."""
    return float(np.minimum(points - checker.bounds_min, checker.bounds_max - points).min())


@dataclass(frozen=True)
class _Candidate:
    """A shifted path, at the points where it is checked (one every ``SHIFT_CHECK`` m of
    path, and its end) and at its waypoints (one every ``SHIFT_SPACING`` m): the sample
    it leaves at and its last one (indices into the arc from the first sample), the
    checked points (n, 3) m with their shift factors, and the waypoints (k, 3) m."""

    leave: int
    last: int
    checked: np.ndarray
    factor: np.ndarray
    #: the waypoints, computed when asked (only a tried route's are)
    waypoints: Callable[[], np.ndarray]


@dataclass(frozen=True)
class _Frame:
    """Where a shift of one size (either sign) runs along the plan: the sample it leaves
    at and its last one (indices into the arc from the first sample), the samples
    where it is checked (one every ``SHIFT_CHECK`` m of path, and its end) with their
    shift factors, and the samples of its waypoints (one every ``SHIFT_SPACING`` m)
    with theirs."""

    leave: int
    last: int
    at: np.ndarray
    factor: np.ndarray
    marks: np.ndarray
    mark_factor: np.ndarray


def _frame(arc: np.ndarray, start_s: float, span: tuple[float, float], axis: str,
           ramp: float) -> _Frame | None:
    """The frame of a shift that leaves the plan at the sample ``start_s`` m of path from
    the first sample, or earlier where the ramp needs the room (``arc``: the path's arc
    from the first sample); None when there is no room to shift and come back."""
    s1, s2 = span
    leave = int(np.searchsorted(arc, min(start_s, max(0.0, s1 - ramp - SHIFT_SPACING))))
    s0 = arc[leave]
    rise = (max(s1 - ramp, min(s0 + SHIFT_SPACING, s1 - RAMP_MIN)), s1)
    fall = (s2, s2 + ramp)
    last = int(np.searchsorted(arc, fall[1] + SHIFT_TAIL))
    if last >= len(arc) or rise[0] < s0:
        return None
    along = arc[leave:last + 1] - s0
    at = leave + np.append(np.searchsorted(along, np.arange(0.0, along[-1], SHIFT_CHECK)),
                           len(along) - 1)
    marks = leave + np.searchsorted(along, np.arange(SHIFT_SPACING, along[-1] - SHIFT_SPACING,
                                                     SHIFT_SPACING))
    return _Frame(leave, last, at, _profile(arc[at], rise, fall, axis), marks,
                  _profile(arc[marks], rise, fall, axis))


def _candidate(plan: Trajectory, first: int, frame: _Frame, direction: np.ndarray,
               offset: float) -> _Candidate:
    """The plan's path shifted by ``offset`` m along ``direction`` (per sample from
    ``first``) in ``frame``."""
    def shifted(index: np.ndarray, factor: np.ndarray) -> np.ndarray:
        return plan.states[first + index, :3] + offset * factor[:, None] * direction[index]

    return _Candidate(frame.leave, frame.last, shifted(frame.at, frame.factor), frame.factor,
                      lambda: shifted(frame.marks, frame.mark_factor))


def shifted_routes(plan: Trajectory, first: int, start: int, cp1: int, cp2: int,
                   checker: ValidityChecker, turn_radius: float) -> Iterator[Route]:
    """The routes (module docstring) from sample ``start`` (or earlier, not before
    ``first``) that keep clear, shortest first (each checked only when the shorter ones
    are done with); ``checker`` holds the obstacles, clearance and bounds."""
    arc = arc_length(plan.states[first:, :3])
    span = (arc[cp1 - first] - SHIFT_HOLD, arc[cp2 - first] + SHIFT_HOLD)
    samples = np.arange(first, len(plan.t))
    directions = {axis: offset_directions(plan, samples, axis) for axis in ("side", "depth")}
    shifts = [(sign * d, "side") for d in HORIZONTAL_SHIFTS for sign in (1.0, -1.0)]
    shifts += [(sign * d, "depth") for d in VERTICAL_SHIFTS for sign in (-1.0, 1.0)]
    candidates = []
    frames: dict[tuple[float, str], _Frame | None] = {}     # a size's frame serves both signs
    for offset, axis in shifts:
        if (abs(offset), axis) not in frames:
            frames[abs(offset), axis] = _frame(arc, float(arc[start - first]), span, axis,
                                               _ramp_length(offset, axis, turn_radius))
        frame = frames[abs(offset), axis]
        if frame is not None:
            found = _candidate(plan, first, frame, directions[axis], offset)
            length = float(np.linalg.norm(np.diff(found.checked, axis=0), axis=1).sum())
            cramped = _room(checker, found.checked) < BOUND_ROOM
            candidates.append((cramped, length, offset, axis, found))
    for cramped, length, offset, axis, found in sorted(candidates, key=lambda c: c[:2]):
        if _clear(checker, found.checked, found.factor):
            yield Route(found.waypoints(), first + found.leave, first + found.last, length,
                        offset, axis, cramped)
