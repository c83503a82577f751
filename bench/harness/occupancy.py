"""The occupancy grid the reference path searches: obstacles rasterised with their clearance.

The grid covers the box where every planning stage works: the scenario's bounds less
the margins a start or goal must keep (``BOUNDS_MARGIN``: 0.5 m horizontally, 2 m in
depth).  A cell is blocked when its centre lies within ``clearance + margin`` of an
obstacle surface, with ``margin`` half the longest move between neighbouring cells
(half the cell diagonal): two free neighbouring centres are then joined by a segment
that keeps the clearance (a distance is 1-Lipschitz), so every grid path is a valid
path and the grid search's answer is an upper bound on the true shortest length.

Distances are exact signed distances to spheres, vertical cylinders and yawed boxes,
evaluated with numpy over the cells of each obstacle's inflated bounding box.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rksp.planner.core.problem import BOUNDS_MARGIN
from rksp.planner.core.scenario import Obstacle, Scenario


@dataclass(frozen=True)
class Grid:
    """A regular grid over ``[low, high]`` (m): ``shape`` cells of ``spacing`` (m)."""

    low: np.ndarray
    spacing: np.ndarray
    shape: tuple[int, int, int]

    @classmethod
    def over(cls, low: np.ndarray, high: np.ndarray, cell: float) -> Grid:
        """Cells of about ``cell`` m (at least 2 per axis) exactly covering the box."""
        extent = np.asarray(high, float) - np.asarray(low, float)
        if np.any(extent <= 0.0):
            raise ValueError(f"empty box from {low} to {high}")
        counts = np.maximum(np.floor(extent / cell).astype(int), 2)
        shape = (int(counts[0]), int(counts[1]), int(counts[2]))
        return cls(np.asarray(low, float), extent / counts, shape)

    def centres(self, axis: int) -> np.ndarray:
        """The cell centres (m) along ``axis``."""
        return self.low[axis] + (np.arange(self.shape[axis]) + 0.5) * self.spacing[axis]

    def centre(self, cell: np.ndarray) -> np.ndarray:
        """Centre(s) (m) of cell index triple(s) ``cell`` (..., 3)."""
        return self.low + (np.asarray(cell, float) + 0.5) * self.spacing

    def cell_of(self, point: np.ndarray) -> tuple[int, int, int]:
        """The cell containing ``point`` (clamped to the grid)."""
        index = np.floor((np.asarray(point, float) - self.low) / self.spacing).astype(int)
        index = np.clip(index, 0, np.asarray(self.shape) - 1)
        return int(index[0]), int(index[1]), int(index[2])

    @property
    def margin(self) -> float:
        """Half the cell diagonal (m): the longest neighbour move's half."""
        return 0.5 * float(np.linalg.norm(self.spacing))


def signed_distance(obstacle: Obstacle, points: np.ndarray) -> np.ndarray:
    """Signed distance (m, negative inside) from ``points`` (..., 3) to ``obstacle``."""
    d = np.asarray(points, float) - obstacle.center
    if obstacle.type == "sphere":
        return np.linalg.norm(d, axis=-1) - obstacle.radius
    if obstacle.type == "cylinder":
        radial = np.hypot(d[..., 0], d[..., 1]) - obstacle.radius
        axial = np.abs(d[..., 2]) - 0.5 * obstacle.height
        outside = np.hypot(np.maximum(radial, 0.0), np.maximum(axial, 0.0))
        return np.where((radial <= 0.0) & (axial <= 0.0), np.maximum(radial, axial), outside)
    c, s = math.cos(obstacle.yaw), math.sin(obstacle.yaw)
    local = np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1], d[..., 2]],
                     axis=-1)
    q = np.abs(local) - 0.5 * obstacle.size
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    return outside + np.minimum(q.max(axis=-1), 0.0)


def half_extents(obstacle: Obstacle) -> np.ndarray:
    """Half edge lengths (m) of the obstacle's axis-aligned bounding box."""
    if obstacle.type == "sphere":
        return np.full(3, obstacle.radius)
    if obstacle.type == "cylinder":
        return np.array([obstacle.radius, obstacle.radius, 0.5 * obstacle.height])
    c, s = abs(math.cos(obstacle.yaw)), abs(math.sin(obstacle.yaw))
    sx, sy, sz = obstacle.size
    return 0.5 * np.array([c * sx + s * sy, s * sx + c * sy, sz])


def working_box(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The scenario's bounds less the start/goal margins (m)."""
    return scenario.bounds_min + BOUNDS_MARGIN, scenario.bounds_max - BOUNDS_MARGIN


def occupancy(scenario: Scenario, cell: float, extra_clearance: float = 0.0
              ) -> tuple[Grid, np.ndarray]:
    """The grid over the working box and its blocked cells (``shape`` booleans): within
    ``clearance + extra_clearance + grid.margin`` of a known static obstacle."""
    grid = Grid.over(*working_box(scenario), cell)
    blocked = np.zeros(grid.shape, dtype=bool)
    reach = scenario.clearance + extra_clearance + grid.margin
    axes = [grid.centres(a) for a in range(3)]
    for obstacle in scenario.obstacles:
        half = half_extents(obstacle) + reach
        ranges = []
        for a in range(3):
            lo = np.searchsorted(axes[a], obstacle.center[a] - half[a], side="left")
            hi = np.searchsorted(axes[a], obstacle.center[a] + half[a], side="right")
            ranges.append(slice(int(lo), int(hi)))
        if any(r.stop <= r.start for r in ranges):
            continue
        _mark(blocked, axes, ranges, obstacle, reach)
    return grid, blocked


#: most cell centres evaluated at once (memory of the distance arrays)
CHUNK = 400_000


def _mark(blocked: np.ndarray, axes: list[np.ndarray], ranges: list[slice],
          obstacle: Obstacle, reach: float) -> None:
    """Block the cells of ``ranges`` within ``reach`` of ``obstacle``, a few depth
    layers at a time."""
    xs, ys = axes[0][ranges[0]], axes[1][ranges[1]]
    layers = max(1, CHUNK // max(1, len(xs) * len(ys)))
    for k0 in range(ranges[2].start, ranges[2].stop, layers):
        k1 = min(k0 + layers, ranges[2].stop)
        points = np.stack(np.meshgrid(xs, ys, axes[2][k0:k1], indexing="ij"), axis=-1)
        blocked[ranges[0], ranges[1], k0:k1] |= signed_distance(obstacle, points) < reach
