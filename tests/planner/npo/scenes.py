"""Small hand-made problems for the NPO tests: a 400 x 200 x 60 m box of water."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from rksp.planner.core.problem import PlanningProblem, build_problem

#: start (heading east along y = 100 m, 30 m deep) and goal ball
START = (20.0, 100.0, 30.0)
GOAL = (340.0, 100.0, 30.0)
#: a zig-zag of 60 m legs, +-30 m either side of the straight line
ZIGZAG = np.array([START, (80.0, 130.0, 30.0), (140.0, 70.0, 30.0), (200.0, 130.0, 30.0),
                   (260.0, 70.0, 30.0)])
#: a sphere on the straight line, and waypoints that fly around it
SPHERE = {"id": "rock", "type": "sphere", "center": [180.0, 100.0, 30.0], "radius": 25.0}
AROUND = np.array([START, (110.0, 100.0, 30.0), (150.0, 150.0, 30.0), (210.0, 150.0, 30.0),
                   (250.0, 100.0, 30.0)])


def problem(obstacles: Sequence[dict[str, Any]] = ()) -> PlanningProblem:
    """The box of water with ``obstacles`` (scenario JSON objects), 2 m clearance."""
    raw = {"name": "npo-test", "bounds": {"min": [0.0, 0.0, 0.0], "max": [400.0, 200.0, 60.0]},
           "start": {"position": list(START), "yaw": 0.0, "pitch": 0.0, "speed": 1.54},
           "goal": {"position": list(GOAL), "radius": 10.0},
           "obstacles": list(obstacles), "clearance": 2.0}
    built = build_problem(raw)
    assert isinstance(built, PlanningProblem), built
    return built
