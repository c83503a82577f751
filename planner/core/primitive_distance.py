"""Exact distances from many points to a few obstacles at once, in numpy.

The validity checker answers one point at a time through FCL's broad phase,
at about 10 us a query (most of it Python around the C++ call).  A
flyability check asks for hundreds of points, a detour's routes for
hundreds more, against a map of a few dozen obstacles: for such maps
:class:`PrimitiveDistance` evaluates every point against every obstacle in
a handful of array operations, with FCL's conventions (distance to the
surface in m; ``-1.0`` for a point on or inside an obstacle, where FCL
reports a collision; ``inf`` with no obstacles).  It is exact on the three
shapes of the scenario format: spheres, boxes (turned about the vertical
by ``yaw``) and vertical cylinders.  Larger maps keep FCL, whose cost grows
with the obstacles near a point rather than with all of them
(``VECTOR_LIMIT``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rksp.planner.core.scenario import Obstacle

#: most obstacles evaluated by array operations (above: FCL's broad phase per point,
#: which is as fast at about 160 obstacles on this machine)
VECTOR_LIMIT = 128
#: points evaluated per block (bounds the (points, obstacles) work arrays)
BLOCK = 4096
#: what FCL reports for a point on or inside an obstacle (a collision, no depth)
INSIDE = -1.0


@dataclass(frozen=True)
class PrimitiveDistance:
    """The obstacles of one map as arrays, by shape, at one time.

    Attributes
    ----------
    sphere_centres : (S, 3) m; sphere_radii : (S,) m.
    box_centres : (B, 3) m; box_half : (B, 3) m half sizes; box_cos, box_sin : (B,)
        of each box's yaw.
    cylinder_centres : (C, 3) m; cylinder_radii : (C,) m; cylinder_half : (C,) m half
        heights.
    """

    sphere_centres: np.ndarray
    sphere_radii: np.ndarray
    box_centres: np.ndarray
    box_half: np.ndarray
    box_cos: np.ndarray
    box_sin: np.ndarray
    cylinder_centres: np.ndarray
    cylinder_radii: np.ndarray
    cylinder_half: np.ndarray

    @classmethod
    def of(cls, obstacles: Sequence[Obstacle], t: float = 0.0) -> PrimitiveDistance:
        """The arrays of ``obstacles`` at time ``t`` (s; a moving one's centre moved by its
        velocity, as :func:`rksp.planner.core.validity.collision_object` places it)."""
        def centres(kind: str) -> np.ndarray:
            return np.array([o.center + o.velocity * t for o in obstacles if o.type == kind],
                            dtype=float).reshape(-1, 3)

        def values(kind: str, value: str) -> np.ndarray:
            return np.array([getattr(o, value) for o in obstacles if o.type == kind],
                            dtype=float)

        yaw = values("box", "yaw")
        boxes = [o for o in obstacles if o.type == "box"]
        return cls(centres("sphere"), values("sphere", "radius"),
                   centres("box"), 0.5 * np.array([o.size for o in boxes],
                                                  dtype=float).reshape(-1, 3),
                   np.cos(yaw), np.sin(yaw),
                   centres("cylinder"), values("cylinder", "radius"),
                   0.5 * values("cylinder", "height"))

    @property
    def count(self) -> int:
        """How many obstacles."""
        return len(self.sphere_radii) + len(self.box_cos) + len(self.cylinder_radii)

    def distances(self, points: np.ndarray) -> np.ndarray:
        """Per point (N, 3), the distance (m) to the nearest obstacle surface: ``INSIDE``
        on or inside one, ``inf`` with no obstacles."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        out = np.empty(len(points))
        for a in range(0, len(points), BLOCK):
            out[a:a + BLOCK] = self._nearest(points[a:a + BLOCK])
        return out

    def _nearest(self, p: np.ndarray) -> np.ndarray:
        best = np.full(len(p), np.inf)
        for per_obstacle in (self._spheres(p), self._boxes(p), self._cylinders(p)):
            if per_obstacle.shape[1]:
                best = np.minimum(best, per_obstacle.min(axis=1))
        return np.where(best <= 0.0, INSIDE, best)

    def _spheres(self, p: np.ndarray) -> np.ndarray:
        gap = p[:, None, :] - self.sphere_centres[None, :, :]
        return np.sqrt((gap * gap).sum(axis=2)) - self.sphere_radii[None, :]

    def _boxes(self, p: np.ndarray) -> np.ndarray:
        """Signed only in sign: the distance outside, <= 0 inside (depth not needed)."""
        gap = p[:, None, :] - self.box_centres[None, :, :]
        c, s = self.box_cos[None, :], self.box_sin[None, :]
        local = np.stack([c * gap[..., 0] + s * gap[..., 1],
                          -s * gap[..., 0] + c * gap[..., 1], gap[..., 2]], axis=2)
        excess = np.abs(local) - self.box_half[None, :, :]
        outside = np.sqrt((np.maximum(excess, 0.0) ** 2).sum(axis=2))
        return np.where((excess <= 0.0).all(axis=2), INSIDE, outside)

    def _cylinders(self, p: np.ndarray) -> np.ndarray:
        gap = p[:, None, :] - self.cylinder_centres[None, :, :]
        radial = np.hypot(gap[..., 0], gap[..., 1]) - self.cylinder_radii[None, :]
        axial = np.abs(gap[..., 2]) - self.cylinder_half[None, :]
        outside = np.hypot(np.maximum(radial, 0.0), np.maximum(axial, 0.0))
        return np.where((radial <= 0.0) & (axial <= 0.0), INSIDE, outside)
