"""The planning problem: a scenario made ready to plan or rejected naming the field; the goal."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from rksp.planner.core.outcome import PlanStatus, Rejection
from rksp.planner.core.problem import Goal, PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario


def load(name: str) -> dict:
    return builtin_scenario(name)


def _with(raw: dict, path: list, value: object) -> dict:
    out = copy.deepcopy(raw)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


@pytest.mark.parametrize(("path", "value", "status", "text"), [
    (["start", "position"], [-5, 30, 10], PlanStatus.INVALID_START, "start.position"),
    (["start", "position"], [200, 200, 12], PlanStatus.INVALID_START, "inside obstacle 's1'"),
    (["start", "position"], [200, 231, 12], PlanStatus.INVALID_START, "within clearance"),
    (["goal", "position"], [370, 370, 60], PlanStatus.INVALID_GOAL, "outside bounds"),
    (["goal", "radius"], 0, PlanStatus.INVALID_PROBLEM, "goal.radius: must be positive"),
    (["clearance"], -1, PlanStatus.INVALID_PROBLEM, "clearance: must be >= 0"),
    (["obstacles", 0, "radius"], "big", PlanStatus.INVALID_PROBLEM, "obstacles[0].radius"),
    (["obstacles", 1, "type"], "cone", PlanStatus.INVALID_PROBLEM, "obstacles[1].type"),
    (["bounds", "max"], [400, 400], PlanStatus.INVALID_PROBLEM, "bounds.max"),
    (["vehicle"], {"m": -3}, PlanStatus.INVALID_PROBLEM, "vehicle.m: must be positive"),
    (["start", "pitch"], 0.5, PlanStatus.INVALID_START, "start.pitch"),
    (["start", "speed"], float("nan"), PlanStatus.INVALID_PROBLEM, "start.speed: must be finite"),
])
def test_invalid_input_status_names_the_field(path: list, value: object, status: PlanStatus,
                                              text: str) -> None:
    rejection = build_problem(_with(load("open-water"), path, value))
    assert isinstance(rejection, Rejection)
    assert rejection.status is status
    assert text in rejection.message
    assert rejection.field is not None and rejection.message.startswith(rejection.field)


def test_missing_section_is_reported() -> None:
    raw = load("open-water")
    del raw["goal"]
    rejection = build_problem(raw)
    assert isinstance(rejection, Rejection)
    assert rejection.message == "goal: is required"
    assert (rejection.field, rejection.reason) == ("goal", "is required")


def test_a_valid_scenario_becomes_a_problem_with_its_goal_ball() -> None:
    raw = load("open-water")
    problem = build_problem(raw)
    assert isinstance(problem, PlanningProblem)
    assert np.array_equal(problem.goal.position, raw["goal"]["position"])
    assert problem.goal.radius == raw["goal"]["radius"] and problem.goal.heading is None
    assert np.array_equal(problem.start_state[:3], raw["start"]["position"])


def test_goal_with_heading_needs_position_and_heading() -> None:
    goal = Goal(np.array([10.0, 0.0, 5.0]), 2.0, heading=math.pi / 2, heading_tolerance=0.5)
    states = np.zeros((4, 12))
    states[:, 0:3] = [[10.0, 0, 5], [10.0, 0, 5], [10.0, 0, 5], [14.0, 0, 5]]
    states[:, 5] = [math.pi / 2, math.pi / 2 + 0.6, math.pi / 2 - 0.4 + 2 * math.pi, math.pi / 2]
    assert goal.reached(states).tolist() == [True, False, True, False]
    assert goal.contains(states[1, :3]) and not goal.contains(states[3, :3])
    assert np.allclose(goal.approach_point(40.0), [10.0, -40.0, 5.0])
    assert Goal(np.zeros(3), 1.0).approach_point(40.0) is None
