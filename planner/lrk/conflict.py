"""Conflicts on the remaining plan: CP1/CP2, the local goal LG and detour points.

CP1 is the first sample after the request time that is invalid - inside the
clearance of a static obstacle, out of bounds, or within clearance of a
moving obstacle predicted at the sample's time (:mod:`rksp.planner.core.validity`).
CP2 is the last invalid sample before ``CLEAR_RUN`` valid samples in a row.
LG is the first valid sample ``LG_OFFSET`` m of arc past CP2.  Detour
points are free points beside the conflict that a repaired path likely
passes: the autopilot's detour flies past one side's chain of them
(:mod:`rksp.planner.lrk.detour`), and they bias the
local trees' sampling (:class:`rksp.planner.rkp.planner.RKPlanner`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rksp.dynamics.state import PSI
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import (
    MovingObstacle,
    ValidityChecker,
    first_conflict,
    space_time_gaps,
)

LG_OFFSET = 40.0      # m along the plan beyond CP2
CLEAR_RUN = 50        # valid samples (5 s at 0.1 s) that end a static conflict
PROBE_STRIDE = 5      # samples between the probes that look for that end
DETOUR_STEP = 4.0     # m between probes when stepping away from the conflict
DETOUR_REACH = 100.0  # m, farthest probe
DETOUR_MARGIN = 8.0   # m beyond the first free probe (room for the vehicle)


def arc_length(positions: np.ndarray) -> np.ndarray:
    """Cumulative arc length (m) along a path (N, 3), starting at 0."""
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def _static_conflict(positions: np.ndarray, checker: ValidityChecker) -> tuple[int, int] | None:
    """(first, last) invalid sample of the first static conflict; the end is found by
    probing every ``PROBE_STRIDE``-th sample until ``CLEAR_RUN`` samples are clear."""
    prefix = checker.valid_prefix(positions)
    if prefix >= len(positions):
        return None
    first = max(prefix - 1, 0)
    probes = np.arange(first + PROBE_STRIDE, len(positions), PROBE_STRIDE)
    if not len(probes):
        return first, min(first + PROBE_STRIDE - 1, len(positions) - 1)
    valid = checker.points_valid(positions[probes])
    # the conflict ends at the last invalid probe before the first CLEAR_RUN clear samples
    run = CLEAR_RUN // PROBE_STRIDE
    runs = np.convolve(valid.astype(int), np.ones(run, dtype=int), mode="valid")
    ends = np.nonzero(runs == run)[0]
    invalid = np.nonzero(~valid[:ends[0] if len(ends) else len(valid)])[0]
    last = int(probes[invalid[-1]]) if len(invalid) else first
    return first, min(last + PROBE_STRIDE - 1, len(positions) - 1)


def find_conflict(plan: Trajectory, t_now: float, checker: ValidityChecker,
                  moving: Sequence[MovingObstacle]) -> tuple[int, int] | None:
    """(CP1, CP2) sample indices of the first conflict after ``t_now`` (s), or None."""
    start = int(np.searchsorted(plan.t, t_now))
    positions = plan.states[start:, :3]
    hits = []
    static = _static_conflict(positions, checker)
    if static is not None:
        hits.append(static)
    meet = first_conflict(plan.t[start:], positions, moving, checker.clearance)
    if meet is not None:
        hits.append((meet.first, meet.last))
    if not hits:
        return None
    first = min(h[0] for h in hits)
    last = max(h[1] for h in hits if h[0] == first)
    return start + first, start + last


def local_goal(plan: Trajectory, cp2: int, checker: ValidityChecker,
               offset: float = LG_OFFSET) -> int:
    """LG: the first sample ``offset`` m past CP2 (along the plan) that is valid for
    ``checker`` (static obstacles and swept moving ones), else the plan's last sample."""
    arc = arc_length(plan.states[:, :3])
    for i in np.nonzero(arc >= arc[cp2] + offset)[0][::10]:
        if checker.point_valid(plan.states[i, :3]):
            return int(i)
    return len(plan.t) - 1


def _free(point: np.ndarray, t: float, checker: ValidityChecker,
          moving: Sequence[MovingObstacle]) -> bool:
    """``point`` is valid, and clear of every moving obstacle predicted at ``t`` s."""
    return checker.point_valid(point) and all(
        space_time_gaps(np.array([t]), point[None, :], ob)[0] > checker.clearance
        for ob in moving)


@dataclass(frozen=True)
class Detours:
    """Free points beside a conflict: all of them (k, 3) m, probe by probe (the hints a
    local tree samples around), and one chain (j, 3) m per side they were found on."""

    points: np.ndarray
    chains: tuple[np.ndarray, ...]


def detour_points(plan: Trajectory, cp1: int, cp2: int, checker: ValidityChecker,
                  moving: Sequence[MovingObstacle] = ()) -> Detours:
    """Free points beside the conflict.

    From the plan's samples at CP1, midway and CP2, step sideways (both sides,
    horizontal and square to the plan's heading there) and vertically (up and
    down) in ``DETOUR_STEP`` m probes, up to ``DETOUR_REACH`` m; on each ray keep
    the point ``DETOUR_MARGIN`` m past the first probe clear of every obstacle
    (moving ones predicted at that sample's time), if it is itself clear.  A
    chain holds one side's points in the plan's order (CP1 to CP2): a detour
    that side passes them in turn; a side with no free point gives no chain."""
    offsets = np.arange(DETOUR_STEP, DETOUR_REACH + DETOUR_STEP, DETOUR_STEP)
    found: list[np.ndarray] = []
    chains: list[list[np.ndarray]] = [[], [], [], []]
    for k in sorted({cp1, (cp1 + cp2) // 2, cp2}):
        x, t = plan.states[k], float(plan.t[k])
        side = np.array([-np.sin(x[PSI]), np.cos(x[PSI]), 0.0])
        rays = (side, -side, np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0]))
        for chain, ray in zip(chains, rays, strict=True):
            for offset in offsets:
                if _free(x[:3] + offset * ray, t, checker, moving):
                    point = x[:3] + (offset + DETOUR_MARGIN) * ray
                    if _free(point, t, checker, moving):
                        found.append(point)
                        chain.append(point)
                    break
    return Detours(np.array(found).reshape(-1, 3), tuple(np.array(c) for c in chains if c))


def shortest_first(start: np.ndarray, chains: Sequence[np.ndarray], goal: np.ndarray
                   ) -> list[np.ndarray]:
    """The chains ordered by the length (m) of the polyline ``start``, their points,
    ``goal``."""

    def length(chain: np.ndarray) -> float:
        points = np.vstack([start, chain, goal])
        return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())

    return sorted(chains, key=length)
