"""The lattice routes beside a conflict: the shortest clear offset profiles.

Routes for the autopilot's detour (:mod:`rksp.planner.lrk.detour`), found
where one uniform shift (:mod:`rksp.planner.lrk.shift`) is not clear, e.g.
through a gap between obstacles beside a plan that already bends around
others, or under a pile of them.  Stations every ``STATION_SPACING`` m of the
plan's path carry offsets as a Frenet-frame lattice does, along one
:class:`Axis`: ``SIDE`` (horizontal, square to the plan's heading, 2 m apart up
to 60 m either side) or ``DEPTH`` (vertical, 1 m apart up to 30 m up or down,
changing by one step a station at most: a slope of 1/6, 9.5 deg, under the 12
deg pitch limit).  A cell is free when it is in bounds and farther from every
obstacle than the clearance plus a margin that grows with the offset to
``SHIFT_MARGIN`` + ``CHORD_ALLOWANCE`` (the plan's own path, offset 0, is as
good as the plan).  Dynamic programming finds
the offset profile from offset 0 at the first station to offset 0 over the last
``SHIFT_TAIL`` m (ending with the plan where it ends sooner: near the goal) that
is shortest (each step's length on the offset curve, with the plan's curvature,
plus ``OFFSET_COST`` per metre of offset and of path) while changing by at most
the axis's steps from one station to the next.  Distances come from FCL only
where the 1-Lipschitz bounds from the nearest coarse samples do not already
decide a cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rksp.dynamics.state import PSI
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import ValidityChecker
from rksp.planner.lrk.conflict import arc_length
from rksp.planner.lrk.shift import (
    CHORD_ALLOWANCE,
    SHIFT_HOLD,
    SHIFT_MARGIN,
    SHIFT_SPACING,
    SHIFT_TAIL,
    Route,
    offset_directions,
)

STATION_SPACING = 6.0    # m of path between stations
OFFSET_COST = 0.01       # cost per m of offset per m of path (keeps near the plan)
MARGIN_RAMP = 10.0       # m of offset over which the margin grows to SHIFT_MARGIN
COARSE_EVERY = 4         # offsets between the cells whose distance is always computed
RAMP_ROOM = 60.0         # m of path after CP2 (past the hold) to come back onto the plan


@dataclass(frozen=True)
class Axis:
    """A lattice's offsets: ``name`` ("side" or "depth"), ``step`` m apart up to
    ``reach`` m either way, changing by at most ``max_change`` steps a station."""

    name: str
    step: float
    reach: float
    max_change: int


SIDE = Axis("side", 2.0, 60.0, 2)
DEPTH = Axis("depth", 1.0, 30.0, 1)


def _free_cells(checker: ValidityChecker, base: np.ndarray, normal: np.ndarray,
                offsets: np.ndarray) -> np.ndarray:
    """(stations, offsets) booleans: the cell is free (module docstring)."""
    need = checker.clearance + (CHORD_ALLOWANCE + SHIFT_MARGIN) * np.minimum(
        1.0, np.abs(offsets) / MARGIN_RAMP)
    points = base[:, None, :] + offsets[None, :, None] * normal[:, None, :]
    n, k = points.shape[:2]
    free = checker.in_bounds(points.reshape(-1, 3)).reshape(n, k)
    coarse = np.unique(np.r_[np.arange(0, k, COARSE_EVERY), k - 1])
    d = np.full((n, k), np.nan)
    d[:, coarse] = checker.distances(points[:, coarse].reshape(-1, 3)).reshape(n, -1)
    # bounds on the rest from the nearest coarse cells (a distance is 1-Lipschitz)
    left = coarse[np.searchsorted(coarse, np.arange(k), side="right") - 1]
    right = coarse[np.minimum(np.searchsorted(coarse, np.arange(k)), len(coarse) - 1)]
    gap_l, gap_r = np.abs(offsets - offsets[left]), np.abs(offsets[right] - offsets)
    low = np.maximum(d[:, left] - gap_l, d[:, right] - gap_r)
    high = np.minimum(d[:, left] + gap_l, d[:, right] + gap_r)
    known = ~np.isnan(d)
    todo = ~known & free & (low <= need) & (high > need)
    d[todo] = checker.distances(points[todo])
    clear = np.where(np.isnan(d), low > need, d > need)
    return free & clear


def _profile(free: np.ndarray, offsets: np.ndarray, curvature: np.ndarray,
             pinned: np.ndarray, axis: Axis) -> np.ndarray | None:
    """Offset index per station of the cheapest profile through free cells, offset 0 at
    the ``pinned`` stations; None when there is none."""
    n, k = free.shape
    zero = int(np.argmin(np.abs(offsets)))
    allowed = free.copy()
    allowed[pinned] = False
    allowed[pinned, zero] = True
    cost = np.full(k, np.inf)
    cost[zero] = 0.0
    came = np.zeros((n, k), dtype=int)
    along = STATION_SPACING * np.maximum(0.2, 1.0 - offsets[None, :] * curvature[:, None])
    for i in range(1, n):
        best, frm = np.full(k, np.inf), np.zeros(k, dtype=int)
        for change in range(-axis.max_change, axis.max_change + 1):
            prev = np.clip(np.arange(k) - change, 0, k - 1)
            step = np.hypot(along[i], axis.step * change) \
                + OFFSET_COST * STATION_SPACING * np.abs(offsets)
            total = np.where((np.arange(k) - change >= 0) & (np.arange(k) - change < k),
                             cost[prev] + step, np.inf)
            better = total < best
            best, frm = np.where(better, total, best), np.where(better, prev, frm)
        cost = np.where(allowed[i], best, np.inf)
        came[i] = frm
    if not np.isfinite(cost[zero]):
        return None
    path = [zero]
    for i in range(n - 1, 0, -1):
        path.append(int(came[i, path[-1]]))
    return np.array(path[::-1])


def lattice_route(plan: Trajectory, start: int, cp1: int, cp2: int,
                  checker: ValidityChecker, axis: Axis = SIDE) -> Route | None:
    """The lattice route (module docstring) along ``axis`` from plan sample ``start``,
    or None."""
    arc = arc_length(plan.states[start:, :3])
    # near the plan's end the route ends with it (the goal), if there is room to come back
    stop = min(arc[cp2 - start] + SHIFT_HOLD + RAMP_ROOM + SHIFT_TAIL, arc[-1])
    if stop < arc[cp2 - start] + SHIFT_HOLD + SHIFT_TAIL:
        return None
    stations = np.arange(0.0, stop, STATION_SPACING)
    index = start + np.searchsorted(arc, stations)
    base = plan.states[index, :3]
    normal = offset_directions(plan, index, axis.name)
    curvature = (np.gradient(np.unwrap(plan.states[index, PSI]), STATION_SPACING)
                 if axis.name == "side" else np.zeros(len(index)))
    offsets = np.arange(-axis.reach, axis.reach + 0.5 * axis.step, axis.step)
    free = _free_cells(checker, base, normal, offsets)
    pinned = np.r_[0, np.nonzero(stations >= stop - SHIFT_TAIL)[0]]
    chosen = _profile(free, offsets, curvature, pinned, axis)
    if chosen is None or not np.any(offsets[chosen]):
        return None
    path = base + offsets[chosen][:, None] * normal
    every = max(1, round(SHIFT_SPACING / STATION_SPACING))
    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    peak = float(offsets[chosen][np.argmax(np.abs(offsets[chosen]))])
    return Route(path[every:-1:every], start, int(index[-1]), length, peak, axis.name)
