"""State and path validity: inside the bounds and ``clearance`` away from obstacles,
static ones and, in space-time, moving ones.

Collision checking is python-fcl over a broad-phase manager
(``DynamicAABBTreeCollisionManager``), so a query's cost grows with the
obstacles near it, not with all obstacles.

Clearance is honoured by swept volumes, not by inflating obstacles: a
path (the vehicle's reference point) is cut into chords of about
``CHORD`` metres of arc, and each chord is an FCL capsule of radius
``clearance + deviation``, where ``deviation`` is the largest distance of
the chord's own samples from it (plus a sagitta bound for the arc between
two samples, 0.15 m apart at cruise: under 2 mm even at the 2.6 m
full-rudder turning radius).  A capsule touches an obstacle exactly when
its chord passes within that radius of the surface, so boxes keep sharp
edges and clearance is exact on every shape, conservative by the
deviation (a few mm).

Moving obstacles (section 3.4): an obstacle reported at stamp time ``t_s``
with centre ``c`` and velocity ``v`` is predicted at ``c + v (t - t_s)``; its
uncertainty grows with the prediction time: every dimension is inflated by
``GROWTH * |t - t_s|`` (radius for spheres, half-size for boxes).  A
trajectory sample at time ``t`` conflicts when the vehicle is within
``clearance`` of the obstacle's predicted, inflated shape at the same ``t``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import fcl
import numpy as np

from rksp.planner.core.chords import CHORD, COARSE_CHORD, MIN_TURN_RADIUS, Chords, checkpoints
from rksp.planner.core.primitive_distance import VECTOR_LIMIT, PrimitiveDistance
from rksp.planner.core.scenario import Obstacle

#: fewer points than this are asked of FCL one by one even on a small map (the array
#: operations' fixed cost is about that of 8 FCL queries)
FEW_POINTS = 8


def _rotation_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def collision_object(obstacle: Obstacle, t: float = 0.0) -> fcl.CollisionObject:
    """The FCL object of an obstacle, at time ``t`` (s) for a moving one."""
    centre = obstacle.center + obstacle.velocity * t
    if obstacle.type == "box":
        geometry = fcl.Box(*obstacle.size)
        return fcl.CollisionObject(geometry, fcl.Transform(_rotation_z(obstacle.yaw), centre))
    if obstacle.type == "sphere":
        return fcl.CollisionObject(fcl.Sphere(obstacle.radius), fcl.Transform(centre))
    return fcl.CollisionObject(fcl.Cylinder(obstacle.radius, obstacle.height),
                               fcl.Transform(centre))


class ValidityChecker:
    """Validity of points and paths against static obstacles and bounds.

    Parameters
    ----------
    obstacles : the obstacles to avoid.
    clearance : least distance (m) from every obstacle surface.
    bounds_min, bounds_max : the box (m) the vehicle's reference point stays in.
    """

    def __init__(self, obstacles: Sequence[Obstacle], clearance: float,
                 bounds_min: np.ndarray, bounds_max: np.ndarray, t: float = 0.0) -> None:
        self.obstacles = tuple(obstacles)
        self.clearance = float(clearance)
        self.bounds_min = np.asarray(bounds_min, dtype=float)
        self.bounds_max = np.asarray(bounds_max, dtype=float)
        self._objects = [collision_object(o, t) for o in self.obstacles]
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        self._manager.registerObjects(self._objects)
        self._manager.setup()
        self._radius = self.clearance
        self._box = (tuple(self.bounds_min.tolist()), tuple(self.bounds_max.tolist()))
        self._probe = fcl.Sphere(max(self.clearance, 1e-9))   # shared by point queries
        self._t = t
        self._primitives: PrimitiveDistance | None = None

    def in_bounds(self, positions: np.ndarray) -> np.ndarray:
        """Boolean per position (N, 3): inside the bounds box."""
        p = np.atleast_2d(positions)
        return np.all((p >= self.bounds_min) & (p <= self.bounds_max), axis=1)

    def distance(self, point: np.ndarray) -> float:
        """Distance (m) from ``point`` to the nearest obstacle surface; <= 0 inside one,
        ``inf`` with no obstacles."""
        if not self._objects:
            return float("inf")
        probe = fcl.CollisionObject(fcl.Sphere(1e-9), fcl.Transform(np.asarray(point, float)))
        data = fcl.DistanceData()
        self._manager.distance(probe, data, fcl.defaultDistanceCallback)
        return float(data.result.min_distance)

    def distances(self, points: np.ndarray) -> np.ndarray:
        """:meth:`distance` of each point (N, 3), m: by array operations on a map of at
        most ``VECTOR_LIMIT`` obstacles (:mod:`rksp.planner.core.primitive_distance`),
        else (or for fewer than ``FEW_POINTS`` points) by FCL point by point."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        if len(self._objects) > VECTOR_LIMIT or len(points) < FEW_POINTS:
            return np.array([self.distance(p) for p in points], dtype=float)
        if self._primitives is None:
            self._primitives = PrimitiveDistance.of(self.obstacles, self._t)
        return self._primitives.distances(points)

    def nearest_obstacle(self, point: np.ndarray) -> str | None:
        """Id of the obstacle nearest to ``point`` (a linear scan: for messages only)."""
        if not self._objects:
            return None
        probe = fcl.CollisionObject(fcl.Sphere(1e-9), fcl.Transform(np.asarray(point, float)))
        distances = [self._distance_to(obj, probe) for obj in self._objects]
        return self.obstacles[int(np.argmin(distances))].id

    @staticmethod
    def _distance_to(obj: fcl.CollisionObject, probe: fcl.CollisionObject) -> float:
        result = fcl.DistanceResult()
        return float(fcl.distance(obj, probe, fcl.DistanceRequest(), result))

    def points_valid(self, points: np.ndarray) -> np.ndarray:
        """:meth:`point_valid` of each point (N, 3): inside the bounds and farther than
        ``clearance`` from every obstacle (by :meth:`distances`)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        inside = self.in_bounds(points)
        if not self._objects or not inside.any():
            return inside
        return inside & (self.distances(points) > self.clearance)

    def point_valid(self, point: np.ndarray) -> bool:
        """Inside the bounds and farther than ``clearance`` from every obstacle."""
        x, y, z = (float(v) for v in point[:3])
        (x0, y0, z0), (x1, y1, z1) = self._box
        if not (x0 <= x <= x1 and y0 <= y <= y1 and z0 <= z <= z1):
            return False
        return not self._touches(fcl.CollisionObject(self._probe,
                                                     fcl.Transform(np.array([x, y, z]))))

    def _touches(self, probe: fcl.CollisionObject) -> bool:
        if not self._objects:
            return False
        data = fcl.CollisionData()
        self._manager.collide(probe, data, _first_hit)
        return bool(data.result.is_collision)

    def valid_prefix(self, positions: np.ndarray) -> int:
        """Number of leading samples of a path (N, 3) that form a valid polyline.

        ``positions[0]`` is taken as valid (a tree vertex already checked).
        Returns ``N`` when the whole path is valid.  A coarse pass (chords of
        ``COARSE_CHORD``) clears most of a path at once; only coarse pieces that
        touch an obstacle are re-checked with fine chords.
        """
        n = len(positions)
        outside = np.nonzero(~self.in_bounds(positions))[0]
        limit = int(outside[0]) if len(outside) else n
        if limit <= 1 or not self._objects:
            return max(limit, 1)
        checked = positions[:limit]
        low, high = checked.min(axis=0) - self._radius, checked.max(axis=0) + self._radius
        if not self._touches(fcl.CollisionObject(fcl.Box(*(high - low)),
                                                 fcl.Transform(0.5 * (low + high)))):
            return limit
        coarse = checkpoints(checked, COARSE_CHORD)
        if len(coarse) >= FEW_POINTS and len(self._objects) <= VECTOR_LIMIT:
            return self._lipschitz_prefix(checked, coarse)
        pieces = Chords.of(checked, coarse, self._radius)
        for k, (a, b) in enumerate(itertools.pairwise(coarse)):
            if not self._touches(pieces.capsule(k)):
                continue
            fine = a + checkpoints(checked[a:b + 1], CHORD)
            hit = self._first_touch(checked, fine)
            if hit is not None:
                return hit + 1
        return limit

    def _lipschitz_prefix(self, positions: np.ndarray, marks: np.ndarray) -> int:
        """:meth:`valid_prefix` of a long path on a small map: the exact distances at the
        coarse marks clear a piece of arc length ``A`` between marks ``a`` and ``b``
        wherever ``(d(a) + d(b) - A) / 2``, less the sagitta bound, exceeds the clearance
        (a distance is 1-Lipschitz: a point ``s`` m of arc from ``a`` has
        ``d >= max(d(a) - s, d(b) - (A - s)) >= (d(a) + d(b) - A) / 2``); only the other
        pieces are checked by fine capsules."""
        steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(steps)])[marks]
        d = self.distances(positions[marks])
        sagitta = float(steps.max()) ** 2 / (8.0 * MIN_TURN_RADIUS)
        clear = 0.5 * (d[:-1] + d[1:] - np.diff(arc)) - sagitta > self.clearance
        for k in np.nonzero(~clear)[0]:
            a, b = int(marks[k]), int(marks[k + 1])
            hit = self._first_touch(positions, a + checkpoints(positions[a:b + 1], CHORD))
            if hit is not None:
                return hit + 1
        return len(positions)

    def _first_touch(self, positions: np.ndarray, marks: np.ndarray) -> int | None:
        pieces = Chords.of(positions, marks, self._radius)
        for k in range(len(marks) - 1):
            if self._touches(pieces.capsule(k)):
                return int(marks[k])
        return None


def _first_hit(o1: fcl.CollisionObject, o2: fcl.CollisionObject, data: fcl.CollisionData
               ) -> bool:
    """A broad-phase callback that stops at the first pair in contact."""
    if not data.done:
        fcl.collide(o1, o2, data.request, data.result)
        data.done = data.result.is_collision
    return bool(data.done)


#: uncertainty growth of a predicted obstacle (m per s of prediction)
GROWTH = 0.05


@dataclass(frozen=True)
class MovingObstacle:
    """A moving obstacle as reported: shape at ``stamp`` (s) and constant velocity."""

    obstacle: Obstacle
    stamp: float

    def at(self, t: float, growth: float = GROWTH) -> Obstacle:
        """The predicted, inflated obstacle at time ``t`` (s)."""
        ob = self.obstacle
        horizon = abs(t - self.stamp)
        centre = ob.center + ob.velocity * (t - self.stamp)
        pad = growth * horizon
        return Obstacle(ob.id, ob.type, centre, size=ob.size + 2 * pad if ob.type == "box"
                        else ob.size, radius=ob.radius + pad, height=ob.height + 2 * pad,
                        yaw=ob.yaw, velocity=ob.velocity)


def space_time_gaps(t: np.ndarray, positions: np.ndarray, moving: MovingObstacle,
                    growth: float = GROWTH) -> np.ndarray:
    """Distance (m) from each sample to the obstacle predicted at that sample's time."""
    ob = moving.obstacle
    dt = t - moving.stamp
    centres = ob.center + np.outer(dt, ob.velocity)
    pad = growth * np.abs(dt)
    rel = positions - centres
    if ob.type == "sphere":
        return np.linalg.norm(rel, axis=1) - (ob.radius + pad)
    c, s = np.cos(ob.yaw), np.sin(ob.yaw)
    local = np.column_stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1],
                             rel[:, 2]])
    q = np.abs(local) - (ob.size / 2.0 + pad[:, None])
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


@dataclass(frozen=True)
class Conflict:
    """First and last conflicting samples (CP1, CP2) and the obstacle ids involved."""

    first: int
    last: int
    obstacles: tuple[str, ...]


def first_conflict(t: np.ndarray, positions: np.ndarray, moving: Sequence[MovingObstacle],
                   clearance: float, growth: float = GROWTH) -> Conflict | None:
    """The conflict of a trajectory with moving obstacles, or None when clear."""
    bad = np.zeros(len(t), dtype=bool)
    ids = []
    for mo in moving:
        hit = space_time_gaps(t, positions, mo, growth) < clearance
        if hit.any():
            bad |= hit
            ids.append(mo.obstacle.id)
    if not bad.any():
        return None
    index = np.nonzero(bad)[0]
    return Conflict(int(index[0]), int(index[-1]), tuple(ids))


def swept_obstacles(moving: Sequence[MovingObstacle], t0: float, t1: float,
                    every: float = 5.0, growth: float = GROWTH) -> list[Obstacle]:
    """Static stand-ins for moving obstacles over ``[t0, t1]``: the predicted shape every
    ``every`` seconds, each padded to cover the motion in between (for local planning)."""
    out = []
    for mo in moving:
        speed = float(np.linalg.norm(mo.obstacle.velocity))
        for k, t in enumerate(np.arange(t0, t1 + every, every)):
            ob = mo.at(float(t), growth)
            pad = speed * every / 2.0
            out.append(Obstacle(f"{ob.id}@{k}", ob.type, ob.center,
                                size=ob.size + 2 * pad if ob.type == "box" else ob.size,
                                radius=ob.radius + pad, height=ob.height, yaw=ob.yaw))
    return out
