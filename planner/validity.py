"""State and path validity: inside the bounds and ``clearance`` away from obstacles.

Collision checking is python-fcl over a broad-phase manager
(``DynamicAABBTreeCollisionManager``), so a query's cost grows with the
obstacles near it, not with all obstacles.

Clearance is honoured by swept volumes, not by inflating obstacles: a
path (the vehicle's reference point) is the polyline through its samples,
cut into chords of at most ``chord`` metres, and each chord is an FCL
capsule of radius ``clearance + sagitta``.  A capsule touches an obstacle
exactly when its chord passes within that radius of the obstacle surface,
so boxes keep sharp edges and clearance is exact on every shape.  The
``sagitta`` term covers the curve between samples: the vehicle's tightest
autopilot turn has a 29 m radius, so the arc leaves a chord of 0.8 m by
at most ``0.8^2 / (8 * 25) = 3.2 mm``.
"""

from __future__ import annotations

from collections.abc import Sequence

import fcl
import numpy as np

from planner.scenario import Obstacle

#: longest chord of a swept path check (m)
CHORD = 0.8
#: radius (m) below which no autopilot-flown path curves; bounds the sagitta
MIN_TURN_RADIUS = 25.0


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


def _chord_capsules(starts: np.ndarray, ends: np.ndarray,
                    radius: float) -> list[fcl.CollisionObject]:
    """FCL capsules (axis along local z) whose axes run from ``starts[i]`` to ``ends[i]``."""
    axis = ends - starts
    length = np.maximum(np.linalg.norm(axis, axis=1), 1e-9)
    z = axis / length[:, None]
    helper = np.where(np.abs(z[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x, axis=1)[:, None]
    y = np.cross(z, x)
    rotations = np.stack([x, y, z], axis=2)
    centres = 0.5 * (starts + ends)
    return [fcl.CollisionObject(fcl.Capsule(radius, float(length[i])),
                                fcl.Transform(rotations[i], centres[i]))
            for i in range(len(starts))]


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
        self._radius = self.clearance + CHORD**2 / (8.0 * MIN_TURN_RADIUS)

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

    def point_valid(self, point: np.ndarray) -> bool:
        """Inside the bounds and farther than ``clearance`` from every obstacle."""
        return bool(self.in_bounds(point)[0]) and not self._touches(
            fcl.CollisionObject(fcl.Sphere(max(self.clearance, 1e-9)),
                                fcl.Transform(np.asarray(point, float))))

    def _touches(self, probe: fcl.CollisionObject) -> bool:
        if not self._objects:
            return False
        data = fcl.CollisionData()
        self._manager.collide(probe, data, fcl.defaultCollisionCallback)
        return bool(data.result.is_collision)

    def valid_prefix(self, positions: np.ndarray) -> int:
        """Number of leading samples of a path (N, 3) that form a valid polyline.

        ``positions[0]`` is taken as valid (a tree vertex already checked).
        Returns ``N`` when the whole path is valid.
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
        marks = _checkpoints(checked)
        capsules = _chord_capsules(checked[marks[:-1]], checked[marks[1:]], self._radius)
        for a, capsule in zip(marks[:-1], capsules, strict=True):
            if self._touches(capsule):
                return a + 1
        return limit


def _checkpoints(positions: np.ndarray) -> list[int]:
    """Indices along a path such that consecutive ones are at most ``CHORD`` apart
    in arc length (always includes the first and last)."""
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    marks = [0]
    for i in range(1, len(positions)):
        if arc[i] - arc[marks[-1]] > CHORD and i - 1 > marks[-1]:
            marks.append(i - 1)
    if marks[-1] != len(positions) - 1:
        marks.append(len(positions) - 1)
    return marks
