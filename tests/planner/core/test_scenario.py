"""Scenario parsing: every malformed or out-of-range field is a ScenarioError naming its path.

Also the regressions of the independent fuzzer's findings: numbers that crashed FCL
(a centre at 1e200 m), escaped as TypeError or OverflowError, or were accepted
although no stage can plan with them (a start speed beyond the vehicle's reach, a
start on a bound, an unreachable cruise speed).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

from rksp.dynamics.parameters import ParameterError, VehicleParameters
from rksp.planner.core.outcome import PlanStatus, Rejection
from rksp.planner.core.problem import BOUNDS_MARGIN, PlanningProblem, build_problem
from rksp.planner.core.scenario import (
    ScenarioError,
    builtin_names,
    builtin_scenario,
    parse_scenario,
)

HUGE = 10**400   # an integer beyond the float range


def _with(path: list, value: object, name: str = "open-water") -> dict:
    """The built-in scenario ``name`` with the field at ``path`` set to ``value``."""
    out = copy.deepcopy(builtin_scenario(name))
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


def _rejected(raw: object, status: PlanStatus = PlanStatus.INVALID_PROBLEM) -> Rejection:
    rejection = build_problem(raw)   # type: ignore[arg-type]
    assert isinstance(rejection, Rejection), "accepted"
    assert rejection.status is status, rejection.message
    assert rejection.field is not None and rejection.message.startswith(f"{rejection.field}: ")
    return rejection


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_scenarios_parse_to_their_json_and_build(name: str) -> None:
    raw = builtin_scenario(name)
    scenario = parse_scenario(raw)
    assert np.array_equal(scenario.bounds_min, raw["bounds"]["min"])
    assert np.array_equal(scenario.start_position, raw["start"]["position"])
    assert scenario.start_speed == raw["start"]["speed"]
    assert scenario.goal_radius == raw["goal"]["radius"]
    assert [o.id for o in scenario.obstacles] == [o["id"] for o in raw["obstacles"]]
    assert all(np.array_equal(o.center, r["center"])
               for o, r in zip(scenario.obstacles, raw["obstacles"], strict=True))
    assert isinstance(build_problem(raw), PlanningProblem)


def test_scenario_error_carries_path_and_reason() -> None:
    with pytest.raises(ScenarioError) as err:
        parse_scenario(_with(["obstacles", 0, "radius"], -2))
    assert (err.value.path, err.value.reason) == ("obstacles[0].radius", "must be positive, got -2")
    assert str(err.value) == "obstacles[0].radius: must be positive, got -2"


def test_a_centre_at_1e200_is_rejected_before_fcl_sees_it() -> None:
    # in a child process: before the fix, FCL's broad phase crashed the interpreter (SIGSEGV)
    code = ("from rksp.planner.core.problem import build_problem\n"
            "from rksp.planner.core.scenario import builtin_scenario\n"
            "raw = builtin_scenario('open-water')\n"
            "raw['obstacles'][0]['center'] = [1e200, 0.0, 0.0]\n"
            "print(build_problem(raw).message)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == ("obstacles[0].center[0]: must be within +-1000000 m,"
                                   " got 1e+200")


@pytest.mark.parametrize(("path", "value", "message"), [
    (["obstacles", 1, "center", 2], -1e200, "obstacles[1].center[2]: must be within +-1000000 m"),
    (["bounds", "max", 0], 2e6, "bounds.max[0]: must be within +-1000000 m, got 2e+06"),
    (["start", "position", 1], -1e7, "start.position[1]: must be within +-1000000 m"),
    (["goal", "position", 0], 1e100, "goal.position[0]: must be within +-1000000 m"),
    (["obstacles", 1, "size", 1], 1e6, "obstacles[1].size[1]: must be in (0, 100000] m"),
    (["obstacles", 1, "size", 1], -0.0, "obstacles[1].size[1]: must be positive, got -0"),
    (["obstacles", 0, "radius"], 5e5, "obstacles[0].radius: must be in (0, 100000] m"),
    (["obstacles", 2, "height"], 0, "obstacles[2].height: must be positive, got 0"),
    (["obstacles", 1, "yaw"], 1e200, "obstacles[1].yaw: must be within +-6.28318530717959 rad"),
    (["start", "yaw"], -7.0, "start.yaw: must be within +-6.28318530717959 rad, got -7"),
    (["start", "pitch"], 2.0, "start.pitch: must be within +-1.5707963267949 rad, got 2"),
    (["start", "speed"], 0.0, "start.speed: must be positive, got 0"),
    (["goal", "radius"], 2e5, "goal.radius: must be in (0, 100000] m, got 200000"),
    (["sensor", "range"], 1e5, "sensor.range: must be in (0, 10000] m, got 100000"),
    (["sensor", "fov"], 7.0, "sensor.fov: must be in (0, 6.28318530717959] rad, got 7"),
    (["clearance"], 1500, "clearance: must be in [0, 1000] m, got 1500"),
    (["clearance"], float("inf"), "clearance: must be finite, got inf"),
])
def test_numbers_outside_their_physical_range_name_field_and_range(path: list, value: object,
                                                                   message: str) -> None:
    assert _rejected(_with(path, value)).message.startswith(message)


def test_moving_obstacle_speeds_are_bounded() -> None:
    raw = _with(["moving_obstacles", 0, "velocity", 1], 30.0, "dynamic")
    assert _rejected(raw).message == ("moving_obstacles[0].velocity[1]: must be within +-25 m/s,"
                                      " got 30")


@pytest.mark.parametrize(("path", "value"), [
    (["obstacles", 0, "center"], [1e6, -1e6, 1e6]),
    (["obstacles", 1, "size"], [1e5, 1e5, 1e5]),
    (["obstacles", 0, "radius"], 1e-9),
    (["start", "yaw"], -2 * math.pi),
    (["sensor", "fov"], 2 * math.pi),
    (["sensor", "range"], 1e4),
    (["clearance"], 0),
])
def test_the_range_limits_themselves_are_accepted(path: list, value: object) -> None:
    scenario = parse_scenario(_with(path, value))
    assert scenario.name == "open-water"


@pytest.mark.parametrize(("path", "value", "message"), [
    (["sensor"], 5, "sensor: must be an object, got int"),
    (["sensor"], ["range"], "sensor: must be an object, got list"),
    (["sensor"], None, "sensor: must be an object, got NoneType"),
    (["start"], 5, "start: must be an object"),
    (["bounds"], [], "bounds: must be an object"),
    (["obstacles", 0, "center"], {"a": 1}, "obstacles[0].center: must be a list of 3 numbers"),
    (["obstacles", 0, "center"], "abc", "obstacles[0].center: must be a list of 3 numbers"),
    (["obstacles", 0, "type"], ["box"], "obstacles[0].type: must be one of"),
    (["obstacles", 0, "id"], [1], "obstacles[0].id: must be a string, got list"),
    (["obstacles"], {"a": 1}, "obstacles: must be a list"),
    (["name"], None, "name: must be a string, got NoneType"),
    (["vehicle"], [1], "vehicle: must be an object"),
    (["vehicle"], {"m": [1]}, "vehicle.m: must be a number, got list"),
])
def test_wrong_types_are_scenario_errors_not_type_errors(path: list, value: object,
                                                         message: str) -> None:
    assert _rejected(_with(path, value)).message.startswith(message)


@pytest.mark.parametrize(("path", "message"), [
    (["obstacles", 0, "center", 0],
     "obstacles[0].center[0]: must be within +-1000000 m, got an integer beyond the float range"),
    (["clearance"], "clearance: must be in [0, 1000] m, got an integer beyond the float range"),
    (["start", "speed"], "start.speed: must be finite, got an integer beyond the float range"),
    (["vehicle"], "vehicle.m: must be finite, got an integer beyond the float range"),
])
def test_integers_beyond_the_float_range_are_rejected_not_overflow_errors(path: list,
                                                                          message: str) -> None:
    value = {"m": HUGE} if path == ["vehicle"] else HUGE
    assert _rejected(_with(path, value)).message == message


def test_a_start_speed_beyond_the_vehicles_reach_is_an_invalid_start() -> None:
    top = VehicleParameters.default().max_speed
    assert top == pytest.approx(math.sqrt(20.0 / 4.326))
    rejection = _rejected(_with(["start", "speed"], 50), PlanStatus.INVALID_START)
    assert rejection.field == "start.speed" and "top speed 2.1502 m/s" in rejection.reason
    assert isinstance(build_problem(_with(["start", "speed"], top)), PlanningProblem)


@pytest.mark.parametrize(("path", "value", "status", "text"), [
    (["start", "position"], [30.0, 30.0, 50.0], PlanStatus.INVALID_START,   # on the depth bound
     "is 0 m from the bounds along z (must be >= 2 m inside)"),
    (["start", "position"], [30.0, 30.0, 1.5], PlanStatus.INVALID_START,
     "is 1.5 m from the bounds along z (must be >= 2 m inside)"),
    (["start", "position"], [0.3, 30.0, 10.0], PlanStatus.INVALID_START,
     "is 0.3 m from the bounds along x (must be >= 0.5 m inside)"),
    (["goal", "position"], [370.0, 370.0, 50.0], PlanStatus.INVALID_GOAL,
     "is 0 m from the bounds along z"),
    (["goal", "position"], [370.0, 399.9, 15.0], PlanStatus.INVALID_GOAL,
     "is 0.1 m from the bounds along y (must be >= 0.5 m inside)"),
])
def test_start_and_goal_must_lie_the_margin_inside_the_bounds(path: list, value: list,
                                                              status: PlanStatus,
                                                              text: str) -> None:
    rejection = _rejected(_with(path, value), status)
    assert rejection.field == ".".join(path)
    assert text in rejection.reason


def test_a_start_and_a_goal_exactly_the_margin_inside_are_accepted() -> None:
    raw = _with(["start", "position"], (np.array([400.0, 400.0, 50.0]) - BOUNDS_MARGIN).tolist())
    raw["goal"]["position"] = BOUNDS_MARGIN.tolist()
    assert isinstance(build_problem(raw), PlanningProblem)


def test_an_unreachable_cruise_speed_is_a_parameter_error() -> None:
    rejection = _rejected(_with(["vehicle"], {"cruise_speed": 2.5}))
    assert rejection.field == "vehicle.cruise_speed"
    assert "beyond reach" in rejection.reason
    slow = dataclasses.replace(VehicleParameters.default(), thrust_max=5.0)   # top 1.075 m/s
    with pytest.raises(ParameterError) as err:
        slow.validate()
    assert err.value.field == "cruise_speed"
    assert str(err.value).startswith("vehicle.cruise_speed: 1.54333 m/s is beyond reach")


@pytest.mark.parametrize("radius", [1.0, 0.5, 0.01])
def test_small_goal_radii_are_accepted(radius: float) -> None:
    # the OCP's goal margin shrinks with the radius (min(1 m, r / 2)); nothing else needs a floor
    problem = build_problem(_with(["goal", "radius"], radius))
    assert isinstance(problem, PlanningProblem)
    assert problem.goal.radius == radius
