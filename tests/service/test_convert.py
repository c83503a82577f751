"""Wire <-> domain (``rksp.service.convert``): the same problem as the library builds, the
library's rejections, a real plan as a finite :class:`Plan`, re-plan updates and answers."""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import numpy as np
import pytest

from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.outcome import PlanStatus, Rejection, ReplanStatus
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import Obstacle, builtin_names, builtin_scenario
from rksp.planner.lrk.update import ReplanMethod, ReplanResult, ReplanStats
from rksp.planner.pipeline import PlanResult, plan
from rksp.planner.rkp.planner import RKPSettings
from rksp.service.convert import (
    changes_json,
    finite_json,
    obstacle_update,
    plan_of,
    problem_of,
    rejected_plan,
    replan_response,
    scenario_dict,
)
from rksp_client.types import Plan, PlanRequest, ReplanRequest, ReplanResponse

ADD = {"id": "new", "type": "box", "center": [100.0, 120.0, 10.0], "size": [8.0, 4.0, 6.0],
       "yaw": 0.5}
REPORT = {"id": "boat", "type": "sphere", "center": [50.0, 60.0, 5.0], "radius": 3.0,
          "velocity": [0.5, -0.25, 0.0], "timestamp_s": 20.0}


def replan_request(**changes: Any) -> ReplanRequest:
    return ReplanRequest.model_validate({"plan_id": "p1", "version": 1, "t": 21.0, **changes})


def shapes(obstacles: tuple[Obstacle, ...]) -> list[tuple[Any, ...]]:
    return [(o.id, o.type, o.center.tolist(), o.size.tolist(), o.radius, o.height, o.yaw,
             o.velocity.tolist()) for o in obstacles]


@pytest.fixture(scope="module")
def planned(sim: ClosedLoopSimulator) -> tuple[PlanningProblem, PlanResult]:
    """The open-water plan (RKP and NPO, seed 0): about 4 s, once per module."""
    problem = problem_of(PlanRequest.model_validate(builtin_scenario("open-water")))
    assert isinstance(problem, PlanningProblem)
    return problem, plan(problem, RKPSettings(seed=0), Deadline.after(30.0), sim=sim)


@pytest.mark.parametrize("name", builtin_names())
def test_problem_of_matches_the_library(name: str) -> None:
    raw = builtin_scenario(name)
    ours, direct = problem_of(PlanRequest.model_validate(raw)), build_problem(raw)
    assert isinstance(ours, PlanningProblem) and isinstance(direct, PlanningProblem)
    np.testing.assert_array_equal(ours.start_state, direct.start_state)
    a, b = ours.scenario, direct.scenario
    for kind in ("obstacles", "unknown_obstacles", "moving_obstacles"):
        assert shapes(getattr(a, kind)) == shapes(getattr(b, kind))
    np.testing.assert_array_equal(a.bounds_min, b.bounds_min)
    np.testing.assert_array_equal(a.goal_position, b.goal_position)
    assert (a.clearance, a.sensor_range, a.sensor_fov, a.current) == (
        b.clearance, b.sensor_range, b.sensor_fov, b.current)
    assert ours.objective == direct.objective and ours.vehicle == direct.vehicle


def test_scenario_dict_leaves_out_the_options_and_unset_fields() -> None:
    raw = {"bounds": {"min": [0, 0, 0], "max": [100, 100, 40]},
           "start": {"position": [10, 10, 10]}, "goal": {"position": [90, 90, 10], "radius": 5},
           "options": {"seed": 4}}
    decoded = scenario_dict(PlanRequest.model_validate(raw))
    assert "options" not in decoded and "yaw" not in decoded["start"]
    assert "sensor" not in decoded and "current" not in decoded
    problem = build_problem(decoded)
    assert isinstance(problem, PlanningProblem) and problem.scenario.start_speed == 1.54


@pytest.mark.parametrize(("options", "field"), [
    ({"arrive_by_s": 500.0}, "arrive_by_s"),      # only with min_energy
    ({"speed": 5.0}, "speed"),                    # beyond the vehicle's top speed
    ({"objective": "min_energy", "arrive_by_s": 1.0}, "arrive_by_s"),   # too soon
])
def test_an_invalid_objective_is_the_library_rejection(options: dict[str, Any],
                                                       field: str) -> None:
    request = PlanRequest.model_validate({**builtin_scenario("open-water"), "options": options})
    rejection = problem_of(request)
    assert isinstance(rejection, Rejection)
    assert rejection.field == field and rejection.status is PlanStatus.INVALID_PROBLEM


def test_geometry_is_a_plan_status_not_a_wire_error() -> None:
    raw = builtin_scenario("open-water")
    raw["goal"]["position"] = [370.0, 370.0, 80.0]          # below the bounds
    rejection = problem_of(PlanRequest.model_validate(raw))
    assert isinstance(rejection, Rejection) and rejection.status is PlanStatus.INVALID_GOAL
    answer = rejected_plan("p9", 1, rejection)
    assert answer.status == "INVALID_GOAL" and answer.message.startswith("goal.position:")
    assert answer.trajectory == [] and answer.stats == {"field": "goal.position"}


def test_finite_json_nulls_every_non_finite_number() -> None:
    value = {"a": math.inf, "b": [1.0, -math.inf, {"c": math.nan}], "d": (np.float64(2.5),),
             "e": "inf", "f": 3, "g": None}
    assert finite_json(value) == {"a": None, "b": [1.0, None, {"c": None}], "d": [2.5],
                                  "e": "inf", "f": 3, "g": None}


def _finite(value: Any) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, list):
        return all(_finite(v) for v in value)
    return True


def test_plan_of_a_real_plan(planned: tuple[PlanningProblem, PlanResult]) -> None:
    _, result = planned
    answer = plan_of("p1", 2, result)
    assert isinstance(answer, Plan) and (answer.plan_id, answer.version) == ("p1", 2)
    assert answer.status == result.status.value == "EXACT"
    assert result.trajectory is not None
    assert len(answer.trajectory) == len(result.trajectory.t) and answer.waypoints
    dumped = answer.model_dump(mode="json")
    assert _finite(dumped)
    assert Plan.model_validate_json(json.dumps(dumped, allow_nan=False)) == answer
    sample = answer.trajectory[-1]
    assert sample.t == pytest.approx(float(result.trajectory.t[-1]))
    assert sample.controls.thrust == pytest.approx(float(result.trajectory.controls[-1, 2]))


def test_plan_of_nulls_a_non_finite_figure(planned: tuple[PlanningProblem, PlanResult]) -> None:
    _, result = planned
    stats = dataclasses.replace(result.stats, path_length_m=math.inf, eta_s=math.nan)
    answer = plan_of("p1", 1, dataclasses.replace(result, stats=stats))
    assert answer.stats["path_length_m"] is None and answer.stats["eta_s"] is None


def test_obstacle_update_of_an_add_and_a_moving_report() -> None:
    update = obstacle_update(replan_request(add=[ADD], moving=[REPORT]))
    assert not isinstance(update, Rejection)
    (box,) = update.static
    assert (box.id, box.type, box.yaw) == ("new", "box", 0.5)
    np.testing.assert_array_equal(box.size, [8.0, 4.0, 6.0])
    assert not box.velocity.any() and update.removed == ()
    (boat,) = update.moving
    assert boat.stamp == 20.0 and boat.obstacle.radius == 3.0
    np.testing.assert_array_equal(boat.obstacle.velocity, [0.5, -0.25, 0.0])
    # predicted from the report: its centre at its timestamp, constant velocity on
    np.testing.assert_allclose(boat.at(24.0, growth=0.0).center, [52.0, 59.0, 5.0])


def test_obstacle_update_replays_the_session() -> None:
    first = replan_request(add=[ADD], moving=[REPORT])
    moved = {**REPORT, "center": [55.0, 58.0, 5.0], "timestamp_s": 30.0}
    second = replan_request(t=31.0, update=[{**ADD, "size": [9.0, 9.0, 9.0]}],
                            remove=["b1"], moving=[moved])
    update = obstacle_update(second, [changes_json(first)], known_ids=["b1", "s1"])
    assert not isinstance(update, Rejection)
    assert [o.id for o in update.static] == ["new"] and update.static[0].size[0] == 9.0
    assert update.removed == ("b1",)
    assert [m.stamp for m in update.moving] == [30.0]
    json.dumps(changes_json(second), allow_nan=False)


@pytest.mark.parametrize(("changes", "field"), [
    ({"add": [{**ADD, "id": "b1"}]}, "add[0].id"),            # a known id
    ({"update": [{**ADD, "id": "ghost"}]}, "update[0].id"),   # an unknown id
    ({"remove": ["ghost"]}, "remove[0]"),
    ({"add": [ADD], "remove": ["new"]}, "remove[0]"),          # named twice
])
def test_obstacle_update_refuses_what_cannot_apply(changes: dict[str, Any], field: str) -> None:
    rejection = obstacle_update(replan_request(**changes), known_ids=["b1"])
    assert isinstance(rejection, Rejection)
    assert rejection.field == field and rejection.status is None


def test_replan_response_sends_the_plan_from_the_request_time(
        planned: tuple[PlanningProblem, PlanResult]) -> None:
    _, result = planned
    trajectory = result.trajectory
    assert trajectory is not None
    start_t = float(trajectory.t[40]) + 0.01
    replanned = ReplanResult(ReplanStatus.REPLANNED, trajectory, 3,
                             ReplanMethod.LOCAL_KINODYNAMIC_PLANNING, (),
                             ReplanStats(latency_ms=12.0, section_t=(start_t, math.inf)))
    answer = replan_response("p1", replanned, start_t)
    assert isinstance(answer, ReplanResponse) and answer.version == 3
    assert answer.method == "local_kinodynamic_planning" and answer.status == "REPLANNED"
    assert answer.section_from_t == pytest.approx(float(trajectory.t[40]))
    assert len(answer.section) == len(trajectory.t) - 40
    assert answer.stats["section_t"] == [start_t, None] and answer.stats["tried"] == []
    valid = dataclasses.replace(replanned, status=ReplanStatus.STILL_VALID, version=2,
                                method=None)
    still = replan_response("p1", valid, start_t)
    assert still.section == [] and still.section_from_t is None and still.method is None


def test_the_schema_example_is_a_valid_problem() -> None:
    (example,) = PlanRequest.model_json_schema()["examples"]
    assert isinstance(problem_of(PlanRequest.model_validate(example)), PlanningProblem)
