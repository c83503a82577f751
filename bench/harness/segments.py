"""Exact validity of straight segments, for the reference path's shortening.

A segment is valid when both ends lie in the box (a box is convex, so the whole segment
does) and the capsule around it of radius ``clearance`` touches no obstacle: the same
swept-capsule test as the project's checker (:class:`rksp.planner.core.validity.
ValidityChecker`), on its FCL objects (:func:`rksp.planner.core.validity.collision_object`),
without the per-path bookkeeping that checker does for sampled trajectories: the
shortening asks tens of thousands of two-point questions.
"""

from __future__ import annotations

from collections.abc import Sequence

import fcl
import numpy as np

from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.validity import collision_object


class SegmentChecker:
    """Segments against ``obstacles`` with ``clearance`` (m) inside ``[low, high]`` (m)."""

    def __init__(self, obstacles: Sequence[Obstacle], clearance: float, low: np.ndarray,
                 high: np.ndarray) -> None:
        self.clearance = max(float(clearance), 1e-9)
        self.low, self.high = np.asarray(low, float), np.asarray(high, float)
        self._objects = [collision_object(o) for o in obstacles]
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        self._manager.registerObjects(self._objects)
        self._manager.setup()

    def inside(self, point: np.ndarray) -> bool:
        """``point`` lies in the box."""
        return bool(np.all(point >= self.low) and np.all(point <= self.high))

    def valid(self, a: np.ndarray, b: np.ndarray) -> bool:
        """The segment from ``a`` to ``b`` (m) stays in the box and ``clearance`` clear."""
        if not (self.inside(a) and self.inside(b)):
            return False
        if not self._objects:
            return True
        axis = np.asarray(b, float) - np.asarray(a, float)
        length = float(np.linalg.norm(axis))
        if length < 1e-9:
            probe = fcl.CollisionObject(fcl.Sphere(self.clearance), fcl.Transform(a))
        else:
            u = axis / length
            # the quaternion (w, x, y, z) = (1 + z.u, z x u), normalised, turns z onto u
            q = np.array([1.0 + u[2], -u[1], u[0], 0.0])
            q = q / np.linalg.norm(q) if q[0] > 1e-9 else np.array([0.0, 1.0, 0.0, 0.0])
            probe = fcl.CollisionObject(fcl.Capsule(self.clearance, length),
                                        fcl.Transform(q, 0.5 * (np.asarray(a) + b)))
        data = fcl.CollisionData()
        self._manager.collide(probe, data, fcl.defaultCollisionCallback)
        return not data.result.is_collision
