"""The RKP search tree: vertices, edges, and a grid index for nearest neighbours.

Vertices keep the full closed-loop state (vehicle, actuators, autopilot
integrators) so an edge grown from a vertex continues the simulation
exactly.  Nearest-neighbour queries use a uniform grid over positions: the
cost of a query depends on the vertices near the sample, not on the tree
size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rksp.dynamics.state import PSI


@dataclass(frozen=True)
class Edge:
    """A simulated branch: ``states`` (n+1, 12) from the parent vertex to the child,
    ``controls`` (n, 3) held over each step, ``closed_loop`` (19) at the child."""

    states: np.ndarray
    controls: np.ndarray
    closed_loop: np.ndarray


class GridIndex:
    """Best-bin-first nearest-neighbour index over a horizontal grid of buckets.

    Points fall into square ``cell`` x ``cell`` buckets by (x, y).  A query
    ranks the occupied buckets by a lower bound of their distance (the
    horizontal distance to the bucket's square) and scans buckets in that
    order until the next bound exceeds the k-th distance found.  Cost
    follows the buckets near the query, not the number of points.
    """

    def __init__(self, cell: float) -> None:
        self.cell = cell
        self._bucket_of: dict[tuple[int, int], int] = {}
        self._corners: list[tuple[int, int]] = []
        self._members: list[list[int]] = []
        self._points: list[np.ndarray] = []
        self._corner_array = np.zeros((0, 2))

    def __len__(self) -> int:
        return len(self._points)

    def add(self, point: np.ndarray) -> None:
        """Index the next point (its index is the insertion order)."""
        key = (math.floor(point[0] / self.cell), math.floor(point[1] / self.cell))
        bucket = self._bucket_of.get(key)
        if bucket is None:
            bucket = len(self._members)
            self._bucket_of[key] = bucket
            self._corners.append(key)
            self._members.append([])
            self._corner_array = np.asarray(self._corners, dtype=float) * self.cell
        self._members[bucket].append(len(self._points))
        self._points.append(np.asarray(point, dtype=float))

    def near(self, point: np.ndarray, k: int) -> np.ndarray:
        """Indices of the ``k`` nearest points (all of them if fewer), nearest first."""
        k = min(k, len(self._points))
        low = self._corner_array
        gap = np.maximum(np.maximum(low - point[:2], point[:2] - (low + self.cell)), 0.0)
        bounds = np.hypot(gap[:, 0], gap[:, 1])
        order = np.argsort(bounds, kind="stable")
        found: list[int] = []
        kth = math.inf
        for bucket in order:
            if len(found) >= k and bounds[bucket] > kth:
                break
            found.extend(self._members[bucket])
            if len(found) >= k:
                dist = np.linalg.norm(np.asarray([self._points[i] for i in found]) - point,
                                      axis=1)
                kth = float(np.partition(dist, k - 1)[k - 1])
        dist = np.linalg.norm(np.asarray([self._points[i] for i in found]) - point, axis=1)
        best = np.argsort(dist, kind="stable")[:k]
        return np.asarray(found)[best]


class Tree:
    """Vertices (closed-loop states) and the edges that reach them."""

    def __init__(self, root: np.ndarray, cell: float) -> None:
        self.closed_loop: list[np.ndarray] = [root]
        self.parent: list[int] = [-1]
        self.edges: list[Edge | None] = [None]
        self.time: list[float] = [0.0]
        self.index = GridIndex(cell)
        self.index.add(root[:3].copy())

    def __len__(self) -> int:
        return len(self.closed_loop)

    def add(self, parent: int, edge: Edge, duration: float) -> int:
        """Add the child at the end of ``edge`` grown from ``parent``; its index."""
        self.closed_loop.append(edge.closed_loop)
        self.parent.append(parent)
        self.edges.append(edge)
        self.time.append(self.time[parent] + duration)
        self.index.add(edge.closed_loop[:3].copy())
        return len(self.closed_loop) - 1

    def position(self, i: int) -> np.ndarray:
        """Position (m) of vertex ``i``."""
        return self.closed_loop[i][:3]

    def heading(self, i: int) -> float:
        """Yaw (rad) of vertex ``i``."""
        return float(self.closed_loop[i][PSI])

    def branch(self, i: int) -> list[int]:
        """Vertex indices from the root to ``i``."""
        path = []
        while i >= 0:
            path.append(i)
            i = self.parent[i]
        return path[::-1]
