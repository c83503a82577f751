"""The wire types (``rksp_client.types``): the built-in scenarios pass, malformed bodies
are refused naming the field, the limits mirror the planner's, the schemas generate."""

from __future__ import annotations

import copy
import json
import typing
from collections.abc import Callable
from typing import Any

import pytest
from pydantic import BaseModel, ValidationError

from rksp.planner.core import current_format
from rksp.planner.core.outcome import PlanStatus, RefineStatus, ReplanStatus
from rksp.planner.core.scenario import RANGES, builtin_names, builtin_scenario
from rksp_client import types as wire
from rksp_client.types import ErrorBody, Plan, PlanRequest, ReplanRequest, ReplanResponse

SPHERE = {"id": "s", "type": "sphere", "center": [200.0, 200.0, 20.0], "radius": 5.0}
MOVER = {"id": "m", "type": "sphere", "center": [0.0, 0.0, 20.0], "radius": 3.0,
         "velocity": [0.5, 0.0, 0.0]}
REPLAN = {"plan_id": "p1", "version": 1, "t": 12.0}


def scenario(**changes: Any) -> dict[str, Any]:
    """The open-water scenario with one known sphere, ``changes`` set on top."""
    raw = copy.deepcopy(builtin_scenario("open-water"))
    raw["obstacles"] = [dict(SPHERE)]
    raw.update(changes)
    return raw


def first_error(model: type[BaseModel], body: Any) -> tuple[tuple[int | str, ...], str]:
    """The ``loc`` and ``type`` of the first error ``model`` finds in ``body``."""
    with pytest.raises(ValidationError) as caught:
        model.model_validate(body)
    error = caught.value.errors()[0]
    return error["loc"], error["type"]


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_scenarios_round_trip(name: str) -> None:
    raw = builtin_scenario(name)
    request = PlanRequest.model_validate(raw)
    dumped = request.model_dump(exclude_none=True, exclude={"options"})
    assert {k: v for k, v in dumped.items() if k in raw} == raw
    assert all(dumped[k] == [] for k in set(dumped) - set(raw))   # only empty defaults
    assert PlanRequest.model_validate_json(request.model_dump_json()) == request
    assert request.options == wire.PlanOptions()


def _set(path: str, value: Any) -> Callable[[dict[str, Any]], None]:
    """A mutation setting ``value`` at the dotted ``path`` (list indices as numbers)."""
    def mutate(raw: dict[str, Any]) -> None:
        *parents, last = [int(p) if p.isdigit() else p for p in path.split(".")]
        node: Any = raw
        for part in parents:
            node = node[part]
        node[last] = value
    return mutate


MALFORMED: list[tuple[str, Callable[[dict[str, Any]], None], tuple[int | str, ...]]] = [
    ("NaN", _set("start.position.0", float("nan")), ("start", "position", 0)),
    ("inf", _set("goal.radius", float("inf")), ("goal", "radius")),
    ("-inf", _set("bounds.min.1", float("-inf")), ("bounds", "min", 1)),
    ("an integer beyond float", _set("bounds.max.2", 10**400), ("bounds", "max", 2)),
    ("a string number", _set("clearance", "2.0"), ("clearance",)),
    ("a boolean number", _set("start.speed", True), ("start", "speed")),
    ("a list for an object", _set("sensor", [80.0]), ("sensor",)),
    ("an object for a list", _set("obstacles", {"a": SPHERE}), ("obstacles",)),
    ("a number for a name", _set("name", 7), ("name",)),
    ("an unknown field", _set("colour", "blue"), ("colour",)),
    ("an unknown obstacle field", _set("obstacles.0.colour", "red"),
     ("obstacles", 0, "sphere", "colour")),
    ("an unknown obstacle type", _set("obstacles.0.type", "cone"), ("obstacles", 0)),
    ("a negative radius", _set("obstacles.0.radius", -2.0),
     ("obstacles", 0, "sphere", "radius")),
    ("a zero box size", _set("obstacles", [{"type": "box", "center": [1, 2, 3],
                                            "size": [1, 0, 1]}]),
     ("obstacles", 0, "box", "size", 1)),
    ("20,001 obstacles", _set("obstacles", [SPHERE] * 20_001), ("obstacles",)),
    ("an id of 65 chars", _set("obstacles.0.id", "x" * 65), ("obstacles", 0, "sphere", "id")),
    ("a 4-vector", _set("obstacles.0.center", [1.0, 2.0, 3.0, 4.0]),
     ("obstacles", 0, "sphere", "center")),
    ("a 2-vector", _set("start.position", [1.0, 2.0]), ("start", "position")),
    ("a coordinate beyond 1e6 m", _set("goal.position.1", 1.5e6), ("goal", "position", 1)),
    ("a yaw beyond a turn", _set("start.yaw", 7.0), ("start", "yaw")),
    ("a name of 201 chars", _set("name", "n" * 201), ("name",)),
    ("a static obstacle's velocity", _set("obstacles.0.velocity", [1.0, 0.0, 0.0]),
     ("obstacles", 0, "sphere", "velocity")),
    ("a moving obstacle without velocity", _set("moving_obstacles", [SPHERE]),
     ("moving_obstacles", 0, "sphere", "velocity")),
    ("a moving cylinder", _set("moving_obstacles", [
        {**MOVER, "type": "cylinder", "height": 3.0}]), ("moving_obstacles", 0)),
    ("a velocity beyond 25 m/s", _set("moving_obstacles", [{**MOVER, "velocity": [0, 30, 0]}]),
     ("moving_obstacles", 0, "sphere", "velocity", 1)),
    ("a current beyond 10 m/s", _set("current", {"type": "uniform", "velocity": [0, 0, 11]}),
     ("current", "uniform", "velocity", 2)),
    ("a grid of one plane", _set("current", {"type": "grid", "origin": [0, 0, 0],
                                             "spacing": [1, 1, 1],
                                             "velocity": [[[[0, 0, 0]] * 2] * 2]}),
     ("current", "grid", "velocity")),
    ("a vehicle override as text", _set("vehicle", {"mass": "heavy"}), ("vehicle", "mass")),
    ("65 vehicle overrides", _set("vehicle", {f"p{i}": 1.0 for i in range(65)}), ("vehicle",)),
    ("flat options", _set("seed", 3), ("seed",)),
    ("a negative seed", _set("options", {"seed": -1}), ("options", "seed")),
    ("a zero budget", _set("options", {"time_budget_s": 0}), ("options", "time_budget_s")),
    ("an unknown objective", _set("options", {"objective": "fast"}), ("options", "objective")),
    ("a speed beyond 10 m/s", _set("options", {"speed": 11.0}), ("options", "speed")),
]


@pytest.mark.parametrize(("mutate", "loc"), [(m, loc) for _, m, loc in MALFORMED],
                         ids=[name for name, _, _ in MALFORMED])
def test_malformed_scenario_is_refused_naming_the_field(
        mutate: Callable[[dict[str, Any]], None], loc: tuple[int | str, ...]) -> None:
    raw = scenario()
    mutate(raw)
    assert first_error(PlanRequest, raw)[0] == loc


@pytest.mark.parametrize(("text", "loc"), [
    ('{"position": [NaN, 0, 10], "speed": 1.5}', ("position", 0)),
    ('{"position": [0, 0, 10], "speed": Infinity}', ("speed",)),
    ('{"position": [0, 0, 1e400]}', ("position", 2)),
])
def test_non_finite_json_text_is_refused(text: str, loc: tuple[int | str, ...]) -> None:
    for body in (json.loads(text), text):
        with pytest.raises(ValidationError) as caught:
            if isinstance(body, str):
                wire.Start.model_validate_json(body)
            else:
                wire.Start.model_validate(body)
        assert caught.value.errors()[0]["loc"] == loc


@pytest.mark.parametrize(("changes", "loc"), [
    ({"add": [{k: v for k, v in SPHERE.items() if k != "id"}]}, ("add", 0, "sphere", "id")),
    ({"update": [SPHERE] * 1001}, ("update",)),
    ({"remove": ["x" * 65]}, ("remove", 0)),
    ({"moving": [{**MOVER}]}, ("moving", 0, "sphere", "timestamp_s")),
    ({"version": 0}, ("version",)),
    ({"t": -1.0}, ("t",)),
    ({"state": {"position": [0, 0, 0], "attitude": [0, 0, 0], "velocity": [1, 0, 0]}},
     ("state", "rates")),
])
def test_malformed_replan_is_refused_naming_the_field(
        changes: dict[str, Any], loc: tuple[int | str, ...]) -> None:
    assert first_error(ReplanRequest, {**REPLAN, **changes})[0] == loc


def test_a_full_replan_request_is_accepted() -> None:
    request = ReplanRequest.model_validate({
        **REPLAN, "add": [SPHERE], "update": [{**SPHERE, "id": "t", "radius": 2.0}],
        "remove": ["b1"], "moving": [{**MOVER, "timestamp_s": 11.5}],
        "state": {"position": [1, 2, 3], "attitude": [0, 0.1, 7.5], "velocity": [1.5, 0, 0],
                  "rates": [0, 0, 0.01]}})
    assert isinstance(request.moving[0], wire.SphereReport)
    assert request.moving[0].timestamp_s == 11.5


def test_limits_mirror_the_planner() -> None:
    assert RANGES["position"].high == wire.MAX_COORDINATE_M
    assert RANGES["size"].high == wire.MAX_SIZE_M
    assert RANGES["velocity"].high == wire.MAX_VELOCITY_MPS
    assert wire.MAX_CURRENT_MPS == RANGES["current"].high == RANGES["current_speed"].high
    assert RANGES["yaw"].high == wire.MAX_YAW_RAD and RANGES["pitch"].high == wire.MAX_PITCH_RAD
    assert RANGES["sensor_range"].high == wire.MAX_SENSOR_RANGE_M
    assert RANGES["fov"].high == wire.MAX_FOV_RAD
    assert RANGES["clearance"].high == wire.MAX_CLEARANCE_M
    assert wire.MAX_GRID_NODES == current_format.MAX_GRID_NODES
    assert wire.MAX_LAYERS == current_format.MAX_LAYERS
    assert tuple(s.value for s in PlanStatus) == wire.PLAN_STATUSES
    assert tuple(s.value for s in RefineStatus) == wire.REFINE_STATUSES
    assert typing.get_args(wire.ReplanStatusName) == tuple(s.value for s in ReplanStatus)


def test_the_limits_themselves_are_accepted() -> None:
    edge = scenario(clearance=wire.MAX_CLEARANCE_M, name="n" * wire.MAX_NAME_CHARS,
                    obstacles=[{**SPHERE, "id": "i" * wire.MAX_ID_CHARS,
                                "center": [-1e6, 1e6, 0], "radius": 1e5}],
                    vehicle={f"p{i}": 1.0 for i in range(wire.MAX_VEHICLE_OVERRIDES)},
                    options={"seed": 2**31 - 1, "time_budget_s": 300, "wait_s": 0})
    request = PlanRequest.model_validate(edge)
    assert request.options.wait_s == 0.0 and request.obstacles[0].radius == 1e5


def test_plan_refuses_non_finite_stats() -> None:
    plan = {"plan_id": "p", "version": 1, "status": "EXACT", "refinement": "REFINED",
            "message": "", "trajectory": [], "waypoints": [],
            "stats": {"flyability": {"min_clearance_m": None}}}
    assert Plan.model_validate(plan).stats["flyability"]["min_clearance_m"] is None
    plan["stats"] = {"flyability": {"checks": [{"worst": float("inf")}]}}
    with pytest.raises(ValidationError, match=r"flyability\.checks\[0\]\.worst"):
        Plan.model_validate(plan)


def test_error_body_and_codes() -> None:
    body = ErrorBody.model_validate({"error": {"code": wire.NOT_FOUND, "message": "no plan"}})
    assert body.error.field is None and body.error.request_id is None
    assert len(set(wire.ERROR_CODES)) == len(wire.ERROR_CODES) == 8
    assert all(code == code.upper() for code in wire.ERROR_CODES)


@pytest.mark.parametrize("model", [PlanRequest, Plan, wire.PlanAccepted, ReplanRequest,
                                   ReplanResponse, ErrorBody])
def test_json_schema_generates(model: type[BaseModel]) -> None:
    schema = model.model_json_schema()
    json.dumps(schema, allow_nan=False)
    for example in schema.get("examples", []):
        model.model_validate(example)


def test_plan_request_schema_nests_the_options() -> None:
    schema = PlanRequest.model_json_schema()
    assert {"bounds", "start", "goal"} <= set(schema["required"])
    assert "options" in schema["properties"] and "seed" not in schema["properties"]
    assert schema["additionalProperties"] is False
    assert schema["examples"][0]["options"]["objective"] == "cruise"
