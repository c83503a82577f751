"""The mission's sonar: range and cone."""

from __future__ import annotations

import numpy as np

from rksp.mission.sonar import sensed
from rksp.planner.core.scenario import parse_obstacle


def test_sonar_sees_only_inside_its_range_and_cone() -> None:
    ob = parse_obstacle({"id": "s", "type": "sphere", "center": [70, 0, 10], "radius": 5}, "s")
    here = np.array([0.0, 0.0, 10.0])
    assert sensed(ob, here, 0.0, 80.0, np.radians(120.0))
    assert not sensed(ob, here, np.pi, 80.0, np.radians(120.0))       # behind
    assert not sensed(ob, here, 0.0, 60.0, np.radians(120.0))         # out of range
    assert sensed(ob, here, np.radians(55.0), 80.0, np.radians(120.0))  # near the cone edge
