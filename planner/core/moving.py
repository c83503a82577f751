"""Moving obstacles: constant-velocity prediction and space-time conflicts (section 3.4).

An obstacle reported at stamp time ``t_s`` with centre ``c`` and velocity
``v`` is predicted at ``c + v (t - t_s)``; its uncertainty grows with the
prediction time: every dimension is inflated by ``GROWTH * |t - t_s|``
(radius for spheres, half-size for boxes).  A trajectory sample at time
``t`` conflicts when the vehicle is within ``clearance`` of the obstacle's
predicted, inflated shape at the same ``t``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rksp.planner.core.scenario import Obstacle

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
