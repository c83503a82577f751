"""The reference path on cases with a known answer: open water, one pillar, a wall."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from bench.harness.grid_search import shortest_cells
from bench.harness.reference import reference_path, to_ball
from rksp.planner.core.problem import PlanningProblem, build_problem

START, GOAL, RADIUS = [50.0, 100.0, 10.0], [350.0, 100.0, 10.0], 10.0


def _problem(obstacles: list[dict[str, Any]], clearance: float = 2.0) -> PlanningProblem:
    problem = build_problem({
        "bounds": {"min": [0, 0, 0], "max": [400, 200, 20]},
        "start": {"position": START, "yaw": 0.0}, "goal": {"position": GOAL, "radius": RADIUS},
        "obstacles": obstacles, "clearance": clearance})
    assert isinstance(problem, PlanningProblem)
    return problem


def test_open_water_reference_is_the_straight_line_to_the_goal_ball() -> None:
    reference = reference_path(_problem([]))
    assert reference is not None
    assert reference.length_m == pytest.approx(300.0 - RADIUS, abs=1e-6)
    speed = _problem([]).vehicle.cruise_speed
    assert reference.duration_s == pytest.approx((300.0 - RADIUS) / speed, rel=1e-9)
    assert np.linalg.norm(reference.path[-1] - GOAL) == pytest.approx(RADIUS, abs=1e-6)


def test_pillar_reference_is_the_tangent_arc_tangent_length() -> None:
    # a full-depth pillar of radius 20 m midway, clearance 2 m: the shortest path wraps
    # a circle of radius 22 m: two tangents of sqrt(d^2 - rho^2) and the arc between
    rho, d = 22.0, 150.0
    pillar = {"id": "p", "type": "cylinder", "center": [200.0, 100.0, 10.0], "radius": 20.0,
              "height": 100.0}
    reference = reference_path(_problem([pillar]))
    assert reference is not None
    exact = 2 * math.sqrt(d**2 - rho**2) + rho * (math.pi - 2 * math.acos(rho / d)) - RADIUS
    assert exact <= reference.length_m <= 1.005 * exact
    # every vertex of the polyline keeps the clearance
    radial = np.hypot(reference.path[:, 0] - 200.0, reference.path[:, 1] - 100.0)
    assert radial.min() >= rho - 1e-6


def test_a_wall_across_the_whole_box_leaves_no_reference() -> None:
    wall = {"id": "w", "type": "box", "center": [200.0, 100.0, 10.0], "size": [10, 400, 100]}
    assert reference_path(_problem([wall])) is None


def test_grid_search_finds_the_shortest_grid_path_around_a_block() -> None:
    blocked = np.zeros((5, 5, 1), dtype=bool)
    blocked[2, 0:4, 0] = True            # a wall with a gap at j = 4
    cells = shortest_cells(blocked, (1.0, 1.0, 1.0), (0, 0, 0), (4, 0, 0))
    assert cells is not None
    assert not blocked[tuple(cells.T)].any()
    steps = np.linalg.norm(np.diff(cells, axis=0), axis=1)
    assert np.all(np.abs(np.diff(cells, axis=0)) <= 1)
    # up the wall to the gap and back down: 4 diagonal and 4 straight moves
    assert steps.sum() == pytest.approx(4 + 4 * math.sqrt(2))


def test_grid_search_says_unreachable() -> None:
    blocked = np.zeros((3, 3, 3), dtype=bool)
    blocked[1] = True
    assert shortest_cells(blocked, (1.0, 1.0, 1.0), (0, 0, 0), (2, 2, 2)) is None
    with pytest.raises(ValueError, match="start cell"):
        shortest_cells(blocked, (1.0, 1.0, 1.0), (1, 0, 0), (2, 2, 2))


def test_to_ball_cuts_where_the_path_enters() -> None:
    path = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [20.0, 0.0, 0.0]])
    cut = to_ball(path, np.array([20.0, 0.0, 0.0]), 4.0)
    assert cut[-1] == pytest.approx([16.0, 0.0, 0.0])
