"""The mission's forward-looking sonar: which obstacles it sees from where.

A cone of full angle ``fov`` (rad) about the vehicle's heading, out to
``sensor_range`` (m), as the scenario's ``sensor`` object gives them; an
obstacle is seen when any part of its horizontal extent (sphere or cylinder
radius, half the box's diagonal) falls inside the cone and the range.
"""

from __future__ import annotations

import math

import numpy as np

from rksp.planner.core.scenario import Obstacle


def sensed(ob: Obstacle, position: np.ndarray, heading: float, sensor_range: float,
           fov: float) -> bool:
    """Whether the sonar at ``position`` (m) looking along ``heading`` (rad) sees ``ob``."""
    extent = ob.radius if ob.type != "box" else 0.5 * float(np.linalg.norm(ob.size[:2]))
    delta = ob.center - position
    if np.linalg.norm(delta) - extent > sensor_range:
        return False
    bearing = math.atan2(delta[1], delta[0])
    off = abs(math.atan2(math.sin(bearing - heading), math.cos(bearing - heading)))
    spread = math.atan2(extent, max(float(np.linalg.norm(delta[:2])), 1e-6))
    return off - spread <= fov / 2.0
