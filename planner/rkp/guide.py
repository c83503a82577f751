"""A geometric guide for RKP's sampling: a taut grid path from the start to the goal.

In clutter a kinodynamic tree crawls: most uniform samples pull it into
obstacles, and the edges are cut before them.  The guide is a cheap
geometric answer to where the free way lies (as sampling-based planners in
clutter do with a quick grid search), used only to bias where the tree is
steered: every edge is still a closed-loop flight of the vehicle, checked as
before (:class:`rksp.planner.rkp.sampler.GuidedSampler` draws near it).

- :func:`occupancy`: cells of ``CELL_M`` m (coarser on maps of more than
  ``MAX_CELLS`` such cells; at least ``MIN_LAYERS`` in depth) whose centre
  lies within the clearance plus half a cell of an obstacle are blocked,
  for all obstacles at once over the cells of their bounding boxes (exact
  distances to spheres, yawed boxes and vertical cylinders), so a thin wall
  still blocks a whole layer of cells;
- :func:`grid_path`: a wavefront from the goal cell over the 26-connected
  free cells (numpy, the cells of one wave step at a time), where a move
  that changes layer costs ``CLIMB_COST`` steps, then the descent from the
  start cell;
- :func:`guide_path`: that path drawn taut (the furthest point in sight over
  free cells, greedily), resampled every ``SPACING_M`` m; None when the grid
  has no way (the planner then samples as without a guide).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rksp.planner.core.scenario import Obstacle

#: m, the grid's horizontal cell (and at most its vertical one)
CELL_M = 10.0
#: fewest depth layers of the grid
MIN_LAYERS = 4
#: most cells of the grid (the wavefront's cost grows with cells times layers of the wave)
MAX_CELLS = 250_000
#: m between two points of the guide returned
SPACING_M = 10.0
#: grid points ahead that :func:`taut` tries to see
LOOK = 64
#: wave steps of a move that changes layer (one for a move within a layer): a layer of 10 m
#: takes ~47 m of run at the 12 deg pitch limit, and the fewest-moves way changed depth at
#: every tie (clutter-10000's guide 54 times, at up to 35 deg), which the run along it
#: (planner/rkp/run.py) cannot fly.  Of 1, 2, 3 and 5, measured on eight generated
#: 10,000-obstacle maps, the run reaches the goal on 0, 4, 4 and 2 of them, and on the
#: harness's own only with 2
CLIMB_COST = 2
#: the wave step of a cell not reached
UNREACHED = np.iinfo(np.int32).max
#: the 26 neighbours of a cell
_STEPS = np.array([d for d in itertools.product((-1, 0, 1), repeat=3) if any(d)])


@dataclass(frozen=True)
class Grid:
    """Cells of size ``cell`` (3,) m from ``origin`` (3,) m, ``shape`` (3,) of them."""

    origin: np.ndarray
    cell: np.ndarray
    shape: tuple[int, int, int]

    @classmethod
    def over(cls, low: np.ndarray, high: np.ndarray, cell: float = CELL_M) -> Grid:
        """The grid of the box ``low``-``high`` (m): cells of ``cell`` m, coarser where
        that would make more than ``MAX_CELLS`` (a wide map costs no more than a small
        one), and at least ``MIN_LAYERS`` in depth."""
        extent = np.asarray(high, float) - np.asarray(low, float)
        while True:
            counts = np.maximum(np.ceil(extent / cell), 1).astype(int)
            counts[2] = max(counts[2], MIN_LAYERS)
            if counts.prod() <= MAX_CELLS:
                break
            cell *= 1.25
        return cls(np.asarray(low, float), extent / counts,
                   (int(counts[0]), int(counts[1]), int(counts[2])))

    def centres(self, cells: np.ndarray) -> np.ndarray:
        """Centres (m) of ``cells`` (k, 3) indices."""
        return self.origin + (np.asarray(cells) + 0.5) * self.cell

    def cell_of(self, point: np.ndarray) -> np.ndarray:
        """The index (3,) of the cell holding ``point`` (clipped into the grid)."""
        index = np.floor((np.asarray(point, float) - self.origin) / self.cell).astype(int)
        return np.clip(index, 0, np.array(self.shape) - 1)


#: most (obstacle, cell) pairs evaluated at once by :func:`occupancy`
PAIRS = 1 << 21


@dataclass(frozen=True)
class _Shapes:
    """The obstacles as arrays: kind (0 sphere, 1 box, 2 cylinder), centre (M, 3) m,
    radius (M,) m, half size (M, 3) m (the box's, or the cylinder's half height in z),
    cos and sin of the yaw (M,)."""

    kind: np.ndarray
    centre: np.ndarray
    radius: np.ndarray
    half: np.ndarray
    cos: np.ndarray
    sin: np.ndarray

    @classmethod
    def of(cls, obstacles: Sequence[Obstacle]) -> _Shapes:
        kinds = {"sphere": 0, "box": 1, "cylinder": 2}
        kind = np.array([kinds[o.type] for o in obstacles], dtype=int)
        half = np.zeros((len(obstacles), 3))
        half[:, 2] = 0.5 * np.array([o.height for o in obstacles], dtype=float)
        boxes = np.nonzero(kind == 1)[0]
        if len(boxes):
            half[boxes] = 0.5 * np.array([obstacles[int(i)].size for i in boxes], dtype=float)
        yaw = np.array([o.yaw for o in obstacles], dtype=float)
        return cls(kind, np.array([o.center for o in obstacles], dtype=float).reshape(-1, 3),
                   np.array([o.radius for o in obstacles], dtype=float), half,
                   np.cos(yaw), np.sin(yaw))

    def bounding_half(self) -> np.ndarray:
        """Half sizes (M, 3) m of the axis-aligned boxes around the obstacles."""
        c, s = np.abs(self.cos), np.abs(self.sin)
        box = np.column_stack([self.half[:, 0] * c + self.half[:, 1] * s,
                               self.half[:, 0] * s + self.half[:, 1] * c, self.half[:, 2]])
        round_ = np.column_stack([self.radius, self.radius,
                                  np.where(self.kind == 2, self.half[:, 2], self.radius)])
        return np.where((self.kind == 1)[:, None], box, round_)

    def gap(self, owner: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Per pair, the distance (m) of ``points[i]`` outside obstacle ``owner[i]`` (0 on
        or inside it); each pair by its own shape's formula only."""
        out = np.empty(len(owner))
        kind = self.kind[owner]
        for shape, distance in enumerate((self._sphere_gap, self._box_gap,
                                          self._cylinder_gap)):
            rows = np.nonzero(kind == shape)[0]
            if len(rows):
                out[rows] = distance(owner[rows], points[rows] - self.centre[owner[rows]])
        return out

    def _sphere_gap(self, owner: np.ndarray, d: np.ndarray) -> np.ndarray:
        return np.maximum(np.sqrt((d * d).sum(axis=1)) - self.radius[owner], 0.0)

    def _box_gap(self, owner: np.ndarray, d: np.ndarray) -> np.ndarray:
        c, s = self.cos[owner], self.sin[owner]
        local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]])
        excess = np.maximum(np.abs(local) - self.half[owner], 0.0)
        return np.sqrt((excess * excess).sum(axis=1))

    def _cylinder_gap(self, owner: np.ndarray, d: np.ndarray) -> np.ndarray:
        radial = np.maximum(np.hypot(d[:, 0], d[:, 1]) - self.radius[owner], 0.0)
        return np.hypot(radial, np.maximum(np.abs(d[:, 2]) - self.half[owner, 2], 0.0))


def _pairs(lo: np.ndarray, dims: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every (obstacle, cell) pair of the cell boxes from ``lo`` (M, 3) of ``dims``
    (M, 3) cells: the owners and the cells (P, 3)."""
    counts = dims.prod(axis=1)
    owner = np.repeat(np.arange(len(dims)), counts)
    k = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    ny, nz = dims[owner, 1], dims[owner, 2]
    cells = np.column_stack([k // (ny * nz), (k // nz) % ny, k % nz])
    return owner, lo[owner] + cells


def occupancy(grid: Grid, obstacles: Sequence[Obstacle], clearance: float) -> np.ndarray:
    """Free cells (bool, ``grid.shape``): none within ``clearance`` plus half a
    horizontal cell (m) of an obstacle."""
    margin = clearance + 0.5 * float(grid.cell[0])
    free = np.ones(grid.shape, dtype=bool)
    if not obstacles:
        return free
    shapes = _Shapes.of(obstacles)
    half = shapes.bounding_half() + margin
    top = np.array(grid.shape) - 1
    lo = np.maximum(np.ceil((shapes.centre - half - grid.origin) / grid.cell - 0.5), 0)
    hi = np.minimum(np.floor((shapes.centre + half - grid.origin) / grid.cell - 0.5), top)
    dims = np.maximum(hi - lo + 1, 0).astype(int)
    counts = dims.prod(axis=1)
    first = 0
    while first < len(counts):
        # obstacles whose pairs fit in one batch (at least one obstacle)
        last = max(int(np.searchsorted(np.cumsum(counts[first:]), PAIRS, "right")), 1) + first
        owner, cells = _pairs(lo[first:last].astype(int), dims[first:last])
        near = cells[shapes.gap(owner + first, grid.centres(cells)) <= margin]
        free[near[:, 0], near[:, 1], near[:, 2]] = False
        first = last
    return free


def grid_path(free: np.ndarray, start: np.ndarray, goal: np.ndarray,
              climb_cost: int = CLIMB_COST) -> np.ndarray | None:
    """Cells (k, 3) of a cheapest 26-connected way from ``start`` to ``goal`` over
    ``free`` cells (both end cells counted free), a move costing one wave step, or
    ``climb_cost`` when it changes layer; None when there is none."""
    padded = np.zeros(np.array(free.shape) + 2, dtype=bool)
    padded[1:-1, 1:-1, 1:-1] = free
    padded[tuple(np.asarray(start) + 1)] = padded[tuple(np.asarray(goal) + 1)] = True
    strides = np.array([padded.shape[1] * padded.shape[2], padded.shape[2], 1])
    offsets = _STEPS @ strides
    cost = np.where(_STEPS[:, 2] != 0, climb_cost, 1)
    level = _wavefront(padded.ravel(), offsets, cost, int((goal + 1) @ strides),
                       int((start + 1) @ strides))
    if level is None:
        return None
    at = int((start + 1) @ strides)
    way, goal_xyz = [at], np.asarray(goal, float) + 1
    while level[at] > 0:
        around = at + offsets
        down = around[level[around] == level[at] - cost]
        xyz = np.column_stack(np.unravel_index(down, padded.shape))
        at = int(down[np.argmin(np.linalg.norm(xyz - goal_xyz, axis=1))])
        way.append(at)
    return np.column_stack(np.unravel_index(np.array(way), padded.shape)) - 1


def _wavefront(free: np.ndarray, offsets: np.ndarray, cost: np.ndarray, source: int,
               target: int) -> np.ndarray | None:
    """Wave steps from ``source`` to every flat cell of ``free`` up to ``target``'s (Dial's
    buckets: the cells of one step expanded at once, each move by its ``cost``; cells
    beyond the target's step hold a bound, unreached ones ``UNREACHED``), or None when
    the target cannot be reached."""
    groups = [(int(c), offsets[cost == c]) for c in np.unique(cost)]
    level = np.full(free.size, UNREACHED, dtype=np.int32)
    level[source] = 0
    frontier, step, pending = np.array([source]), 0, set()
    while level[target] > step:
        for c, moves in groups:
            reach = (frontier[:, None] + moves[None, :]).ravel()
            reach = reach[free[reach] & (level[reach] > step + c)]
            if len(reach):
                level[reach] = step + c
                pending.add(step + c)
        if not pending:
            return None
        step = min(pending)
        pending.discard(step)
        frontier = np.flatnonzero(level == step)
    return level


def _in_sight(grid: Grid, free: np.ndarray, a: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """For each of ``ends`` (k, 3) m, whether the segment from ``a`` m crosses free cells
    only (sampled every quarter cell)."""
    span = float(np.linalg.norm(ends - a, axis=1).max())
    marks = np.linspace(0.0, 1.0, max(int(np.ceil(4.0 * span / grid.cell.min())), 2))
    points = a + marks[None, :, None] * (ends - a)[:, None, :]
    cells = np.floor((points - grid.origin) / grid.cell).astype(int)
    cells = np.clip(cells, 0, np.array(grid.shape) - 1)
    return free[cells[..., 0], cells[..., 1], cells[..., 2]].all(axis=1)


def taut(grid: Grid, free: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``points`` (k, 3) m with every point dropped that the one before can see past:
    the corners of the way (its ends included)."""
    kept, i = [0], 0
    while i < len(points) - 1:
        seen = np.nonzero(_in_sight(grid, free, points[i], points[i + 1:i + 1 + LOOK]))[0]
        i = i + 1 + (int(seen.max()) if len(seen) else 0)
        kept.append(i)
    return points[kept]


@dataclass(frozen=True)
class Guide:
    """A taut way to the goal: ``points`` (k, 3) m about every ``SPACING_M`` m."""

    points: np.ndarray

    @property
    def length(self) -> float:
        """m along the points."""
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())


def resample(corners: np.ndarray, spacing: float = SPACING_M) -> Guide:
    """Points every ``spacing`` m along the polyline ``corners`` (k, 3), its ends kept."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(corners, axis=0), axis=1))])
    marks = np.append(np.arange(0.0, arc[-1], spacing), arc[-1])
    return Guide(np.column_stack([np.interp(marks, arc, corners[:, k]) for k in range(3)]))


def guide_path(low: np.ndarray, high: np.ndarray, obstacles: Sequence[Obstacle],
               clearance: float, start: np.ndarray, goal: np.ndarray,
               cell: float = CELL_M) -> Guide | None:
    """The guide from ``start`` to ``goal`` (m) through the free cells of the box
    ``low``-``high`` (module docstring), or None when the grid has no way."""
    grid = Grid.over(low, high, cell)
    free = occupancy(grid, obstacles, clearance)
    cells = grid_path(free, grid.cell_of(start), grid.cell_of(goal))
    if cells is None:
        return None
    free[tuple(grid.cell_of(start))] = free[tuple(grid.cell_of(goal))] = True
    way = np.vstack([start, grid.centres(cells[1:-1]), goal]) if len(cells) > 2 \
        else np.vstack([start, goal])
    return resample(taut(grid, free, way))
