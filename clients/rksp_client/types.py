"""The wire types of the planner service, shared by the server, the CLI and this client.

Pydantic v2 models of ``POST /plan`` (a scenario of docs/scenario-format.md with
its ``options`` nested as one object), ``GET /plans/{id}``, ``POST /replan``
and the error body.  Every model forbids unknown fields and non-finite numbers
(NaN, inf, and ``1e400``, which JSON decodes to inf); every number of a request
is a JSON number, never a boolean or a string.  The size and count limits
below mirror the planner's own checks (``rksp.planner.core.scenario.RANGES``),
so that no absurd number or list reaches it; the planner stays the authority
for the physics: a start inside an obstacle or a goal the current keeps out of
reach is a plan's status, not a wire error.  Optional scenario fields left out
(None) take the planner's defaults.  SI units: m, s, rad, m/s, N.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field

#: the most obstacles of each scenario list, and the most objects of a re-plan list
MAX_OBSTACLES, MAX_UPDATES = 20_000, 1000
#: characters of an obstacle id, a scenario name and its description
MAX_ID_CHARS, MAX_NAME_CHARS, MAX_DESCRIPTION_CHARS = 64, 200, 2000
#: m, each coordinate of a position; m, a size, radius or height (and > 0)
MAX_COORDINATE_M, MAX_SIZE_M = 1.0e6, 1.0e5
#: m/s, each component of an obstacle's (and the vehicle's) velocity; of the current
MAX_VELOCITY_MPS, MAX_CURRENT_MPS = 25.0, 10.0
#: rad, a yaw or a current's direction; rad, the start pitch
MAX_YAW_RAD, MAX_PITCH_RAD = 2.0 * math.pi, math.pi / 2.0
#: m, the sensor range; rad, its full field of view; m, the clearance
MAX_SENSOR_RANGE_M, MAX_FOV_RAD, MAX_CLEARANCE_M = 1.0e4, 2.0 * math.pi, 1.0e3
#: nodes of a gridded current (in all), layers of a depth profile, vehicle overrides
MAX_GRID_NODES, MAX_LAYERS, MAX_VEHICLE_OVERRIDES = 200_000, 1000, 64
#: the largest seed; s, the largest time budget and wait; s, the default wait
MAX_SEED, MAX_BUDGET_S, DEFAULT_WAIT_S = 2**31 - 1, 300.0, 30.0
#: m/s, the largest requested speed; s, the latest arrival and mission time
MAX_SPEED_MPS, MAX_MISSION_TIME_S = 10.0, 1.0e6
#: rad, each Euler angle of a reported vehicle state (yaw unwrapped); rad/s, each rate
MAX_STATE_ANGLE_RAD, MAX_RATE_RADPS = 1.0e3, 10.0

#: the values of a plan's ``status`` (the planner's PlanStatus) and ``refinement``
PLAN_STATUSES = ("EXACT", "APPROXIMATE", "TIMEOUT", "INVALID_START", "INVALID_GOAL",
                 "INVALID_PROBLEM")
REFINE_STATUSES = ("REFINED", "NOT_REQUESTED", "NO_PATH", "OUT_OF_TIME", "SOLVER_FAILED",
                   "CERTIFICATE_FAILED", "TOO_LONG", "JOIN_FAILED")
ReplanStatusName = Literal["STILL_VALID", "REPLANNED", "NO_SAFE_REPLAN"]

#: error codes of :class:`ErrorDetail`
INVALID_REQUEST, NOT_FOUND, UNAUTHORIZED = "INVALID_REQUEST", "NOT_FOUND", "UNAUTHORIZED"
VERSION_CONFLICT, OVERLOADED = "VERSION_CONFLICT", "OVERLOADED"
PAYLOAD_TOO_LARGE, INTERNAL = "PAYLOAD_TOO_LARGE", "INTERNAL"
METHOD_NOT_ALLOWED = "METHOD_NOT_ALLOWED"
ERROR_CODES = (INVALID_REQUEST, NOT_FOUND, UNAUTHORIZED, VERSION_CONFLICT, OVERLOADED,
               PAYLOAD_TOO_LARGE, METHOD_NOT_ALLOWED, INTERNAL)


def _number(low: float | None = None, high: float | None = None, *,
            open_low: bool = False) -> Any:
    """A strict JSON number in ``[low, high]`` (``(low, high]`` when ``open_low``)."""
    if open_low:
        return Field(strict=True, gt=low, le=high)
    return Field(strict=True, ge=low, le=high)


#: exactly three entries (a list; a tuple too when validating Python objects)
_THREE = Field(min_length=3, max_length=3)
#: nodes along one axis of a grid: at least 2, and 2 x 2 x this at most
_AXIS = Field(min_length=2, max_length=MAX_GRID_NODES // 4)


def finite_tree(value: Any, path: str = "") -> Any:
    """``value`` itself if no float nested in its dicts and lists is non-finite;
    ``ValueError`` naming the first one's path otherwise."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{path or 'value'}: must be finite (or null), got {value}")
    if isinstance(value, dict):
        for key, item in value.items():
            finite_tree(item, f"{path}.{key}" if path else str(key))
    elif isinstance(value, list | tuple):
        for i, item in enumerate(value):
            finite_tree(item, f"{path}[{i}]")
    return value


def _grid_nodes(velocity: list[list[list[list[float]]]]) -> list[list[list[list[float]]]]:
    """``velocity`` itself if it holds at most :data:`MAX_GRID_NODES` nodes."""
    nodes = sum(len(row) for plane in velocity for row in plane)
    if nodes > MAX_GRID_NODES:
        raise ValueError(f"must have at most {MAX_GRID_NODES} nodes, got {nodes}")
    return velocity


Coordinate = Annotated[float, _number(-MAX_COORDINATE_M, MAX_COORDINATE_M)]
Length = Annotated[float, _number(0.0, MAX_SIZE_M, open_low=True)]
VelocityComponent = Annotated[float, _number(-MAX_VELOCITY_MPS, MAX_VELOCITY_MPS)]
CurrentComponent = Annotated[float, _number(-MAX_CURRENT_MPS, MAX_CURRENT_MPS)]
Yaw = Annotated[float, _number(-MAX_YAW_RAD, MAX_YAW_RAD)]
Seconds = Annotated[float, _number(0.0, MAX_MISSION_TIME_S)]
ObstacleId = Annotated[str, Field(strict=True, max_length=MAX_ID_CHARS)]
StateAngle = Annotated[float, _number(-MAX_STATE_ANGLE_RAD, MAX_STATE_ANGLE_RAD)]
Rate = Annotated[float, _number(-MAX_RATE_RADPS, MAX_RATE_RADPS)]
Position = Annotated[list[Coordinate], _THREE]
Size = Annotated[list[Length], _THREE]
Velocity = Annotated[list[VelocityComponent], _THREE]
CurrentVector = Annotated[list[CurrentComponent], _THREE]
Vector3 = Annotated[list[float], _THREE]
Stats = Annotated[dict[str, Any], AfterValidator(finite_tree)]


class WireModel(BaseModel):
    """The base of every wire model: unknown fields and non-finite numbers rejected."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class ResponseModel(BaseModel):
    """The base of what the service answers: unknown fields ignored (a newer server may
    add some; deployed clients keep working), non-finite numbers rejected."""

    model_config = ConfigDict(extra="ignore", allow_inf_nan=False)


class Bounds(WireModel):
    """The axis-aligned box (m, NED) the vehicle stays in; ``max`` > ``min`` per axis."""

    min: Position
    max: Position


class Start(WireModel):
    """The start: ``position`` (m), ``yaw`` and ``pitch`` (rad, default 0) and the
    ``speed`` through the water (m/s, default 1.54)."""

    position: Position
    yaw: Yaw | None = None
    pitch: Annotated[float, _number(-MAX_PITCH_RAD, MAX_PITCH_RAD)] | None = None
    speed: Annotated[float, _number(0.0, None, open_low=True)] | None = None


class Goal(WireModel):
    """The goal ball: centre ``position`` (m) and ``radius`` (m)."""

    position: Position
    radius: Length


class SphereObstacle(WireModel):
    """A sphere: ``center`` (m) and ``radius`` (m); ``id`` defaults to its JSON path."""

    type: Literal["sphere"]
    id: ObstacleId | None = None
    center: Position
    radius: Length


class BoxObstacle(WireModel):
    """A box: ``center`` (m), full edge lengths ``size`` (m), ``yaw`` (rad, default 0)."""

    type: Literal["box"]
    id: ObstacleId | None = None
    center: Position
    size: Size
    yaw: Yaw | None = None


class CylinderObstacle(WireModel):
    """A vertical cylinder: ``center`` (m) at its middle, ``radius`` and full ``height`` (m)."""

    type: Literal["cylinder"]
    id: ObstacleId | None = None
    center: Position
    radius: Length
    height: Length


class MovingSphere(SphereObstacle):
    """A moving sphere: ``center`` (m) at t = 0, constant ``velocity`` (m/s, NED)."""

    velocity: Velocity


class MovingBox(BoxObstacle):
    """A moving box: ``center`` (m) at t = 0, constant ``velocity`` (m/s, NED)."""

    velocity: Velocity


Obstacle = Annotated[SphereObstacle | BoxObstacle | CylinderObstacle,
                     Field(discriminator="type")]
MovingObstacle = Annotated[MovingSphere | MovingBox, Field(discriminator="type")]


class Sensor(WireModel):
    """The sonar: ``range`` (m, default 80) and full cone ``fov`` (rad, default 2.0944)."""

    range: Annotated[float, _number(0.0, MAX_SENSOR_RANGE_M, open_low=True)] | None = None
    fov: Annotated[float, _number(0.0, MAX_FOV_RAD, open_low=True)] | None = None


class UniformCurrent(WireModel):
    """One water velocity (m/s, NED) everywhere."""

    type: Literal["uniform"]
    velocity: CurrentVector


class CurrentLayer(WireModel):
    """A layer of a depth profile: ``depth`` (m, down), ``speed`` (m/s) and the
    ``direction`` the water flows towards (rad, clockwise from north)."""

    depth: Coordinate
    speed: Annotated[float, _number(0.0, MAX_CURRENT_MPS)]
    direction: Yaw


class DepthProfileCurrent(WireModel):
    """Layers of strictly increasing depth, linear in depth between them."""

    type: Literal["depth_profile"]
    layers: Annotated[list[CurrentLayer], Field(min_length=1, max_length=MAX_LAYERS)]


class GridCurrent(WireModel):
    """Velocities (m/s, NED) at the nodes ``origin + [i, j, k] * spacing`` (m) of a
    regular grid, nested north, east, depth; at least 2 nodes along each axis and at
    most :data:`MAX_GRID_NODES` in all."""

    type: Literal["grid"]
    origin: Position
    spacing: Size
    velocity: Annotated[list[Annotated[list[Annotated[list[CurrentVector], _AXIS]], _AXIS]],
                        _AXIS, AfterValidator(_grid_nodes)]


Current = Annotated[UniformCurrent | DepthProfileCurrent | GridCurrent,
                    Field(discriminator="type")]
VehicleOverrides = Annotated[
    dict[Annotated[str, Field(max_length=MAX_ID_CHARS)], Annotated[float, _number()]],
    Field(max_length=MAX_VEHICLE_OVERRIDES)]
Obstacles = Annotated[list[Obstacle], Field(max_length=MAX_OBSTACLES)]

_EXAMPLE: dict[str, Any] = {
    "name": "tiny", "bounds": {"min": [0, 0, 0], "max": [400, 400, 50]},
    "start": {"position": [30, 30, 10], "yaw": 0.785398, "speed": 1.54},
    "goal": {"position": [370, 370, 15], "radius": 10.0},
    "obstacles": [{"id": "s1", "type": "sphere", "center": [200, 200, 12], "radius": 25}],
    "clearance": 2.0,
}


class Scenario(WireModel):
    """A planning problem of docs/scenario-format.md (NED, m, rad, m/s): known
    ``obstacles``, ``unknown_obstacles`` (revealed by the sensor), ``moving_obstacles``,
    the ``clearance`` (m, default 0) kept from every surface, ``vehicle`` parameter
    overrides and the water's ``current`` (still water when absent)."""

    model_config = ConfigDict(json_schema_extra={"examples": [_EXAMPLE]})

    name: Annotated[str, Field(strict=True, max_length=MAX_NAME_CHARS)] | None = None
    description: Annotated[str, Field(strict=True, max_length=MAX_DESCRIPTION_CHARS)] | None = None
    bounds: Bounds
    start: Start
    goal: Goal
    obstacles: Obstacles = []
    unknown_obstacles: Obstacles = []
    moving_obstacles: Annotated[list[MovingObstacle], Field(max_length=MAX_OBSTACLES)] = []
    sensor: Sensor | None = None
    clearance: Annotated[float, _number(0.0, MAX_CLEARANCE_M)] | None = None
    vehicle: VehicleOverrides | None = None
    current: Current | None = None


class PlanOptions(WireModel):
    """How to plan: RKP's ``seed``; ``time_budget_s`` (s) for the whole plan; whether to
    ``refine`` with NPO; ``wait_s`` (s): how long ``POST /plan`` holds the request for the
    plan (0: answer at once with :class:`PlanAccepted`, 202; a plan not done by then is
    also answered 202, to be fetched from its location); the ``objective``, its ``speed``
    through the water (m/s) and, for ``min_energy``, the arrival deadline ``arrive_by_s``
    (s)."""

    seed: Annotated[int, Field(strict=True, ge=0, le=MAX_SEED)] = 0
    time_budget_s: Annotated[float, _number(0.0, MAX_BUDGET_S, open_low=True)] = 30.0
    refine: Annotated[bool, Field(strict=True)] = True
    wait_s: Annotated[float, _number(0.0, MAX_BUDGET_S)] = DEFAULT_WAIT_S
    objective: Literal["cruise", "min_time", "min_energy"] = "cruise"
    speed: Annotated[float, _number(0.0, MAX_SPEED_MPS, open_low=True)] | None = None
    arrive_by_s: Annotated[float, _number(0.0, MAX_MISSION_TIME_S, open_low=True)] | None = None


class PlanRequest(Scenario):
    """The body of ``POST /plan``: a scenario, with its options nested as ``options``."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {**_EXAMPLE, "options": {"seed": 0, "time_budget_s": 30.0, "objective": "cruise"}}]})

    options: PlanOptions = Field(default_factory=PlanOptions)


class Controls(ResponseModel):
    """Actuator positions held until the next sample: fins (rad), thrust (N)."""

    rudder: float
    elevator: float
    thrust: float


class Sample(ResponseModel):
    """One trajectory sample at ``t`` (s): ``position`` (m, NED), ``attitude`` (roll, pitch,
    yaw, rad), body-frame ``velocity`` over ground and ``velocity_water`` through the water
    (m/s), body ``rates`` (rad/s) and the ``controls`` held from ``t`` on."""

    t: float
    position: Vector3
    attitude: Vector3
    velocity: Vector3
    velocity_water: Vector3
    rates: Vector3
    controls: Controls


class Waypoint(ResponseModel):
    """A waypoint of the plan: ``position`` (m), heading ``yaw`` (rad), plan time ``t`` (s)."""

    position: Vector3
    yaw: float
    t: float


class Plan(ResponseModel):
    """A plan (``GET /plans/{id}``, or ``POST /plan`` when done within ``wait_s``):
    ``status`` one of :data:`PLAN_STATUSES` (only ``EXACT`` is a success), ``refinement``
    one of :data:`REFINE_STATUSES`, the ``trajectory`` samples (0.1 s or less apart), the
    ``waypoints`` and the planner's figures ``stats`` (no non-finite number: null)."""

    plan_id: str
    version: Annotated[int, Field(ge=1)]
    status: str
    refinement: str
    message: str
    trajectory: list[Sample]
    waypoints: list[Waypoint]
    stats: Stats


class PlanAccepted(ResponseModel):
    """A plan still in work (202): fetch it from ``location`` (``/plans/{plan_id}``);
    ``version`` None until its first version exists."""

    plan_id: str
    version: Annotated[int, Field(ge=1)] | None = None
    status: Literal["PENDING", "RUNNING"]
    location: str


class SphereUpdate(SphereObstacle):
    """A sphere added or updated by a re-plan (``id`` required)."""

    id: ObstacleId


class BoxUpdate(BoxObstacle):
    """A box added or updated by a re-plan (``id`` required)."""

    id: ObstacleId


class CylinderUpdate(CylinderObstacle):
    """A cylinder added or updated by a re-plan (``id`` required)."""

    id: ObstacleId


StaticUpdate = Annotated[SphereUpdate | BoxUpdate | CylinderUpdate, Field(discriminator="type")]


class SphereReport(MovingSphere):
    """A sighting of a moving sphere: ``center`` (m) at ``timestamp_s`` (s, mission time),
    its ``velocity`` (m/s) then."""

    id: ObstacleId
    timestamp_s: Seconds


class BoxReport(MovingBox):
    """A sighting of a moving box: ``center`` (m) at ``timestamp_s`` (s, mission time),
    its ``velocity`` (m/s) then."""

    id: ObstacleId
    timestamp_s: Seconds


MovingReport = Annotated[SphereReport | BoxReport, Field(discriminator="type")]


class VehicleState(WireModel):
    """The vehicle's 12-state: ``position`` (m, NED), ``attitude`` (roll, pitch, yaw, rad),
    body-frame ``velocity`` over ground (m/s) and body ``rates`` (rad/s)."""

    position: Position
    attitude: Annotated[list[StateAngle], _THREE]
    velocity: Velocity
    rates: Annotated[list[Rate], _THREE]


class ReplanRequest(WireModel):
    """The body of ``POST /replan``: re-plan version ``version`` of ``plan_id`` at mission
    time ``t`` (s), with static obstacles to ``add`` (new ids), ``update`` (known ids) and
    ``remove`` (ids), and sightings of ``moving`` obstacles."""

    plan_id: str
    version: Annotated[int, Field(strict=True, ge=1)]
    t: Seconds
    state: VehicleState | None = None
    add: Annotated[list[StaticUpdate], Field(max_length=MAX_UPDATES)] = []
    update: Annotated[list[StaticUpdate], Field(max_length=MAX_UPDATES)] = []
    remove: Annotated[list[ObstacleId], Field(max_length=MAX_UPDATES)] = []
    moving: Annotated[list[MovingReport], Field(max_length=MAX_UPDATES)] = []


class ReplanResponse(ResponseModel):
    """A re-plan's answer: the plan's new ``version`` (the same for ``STILL_VALID``), the
    ``method`` that gave it, and the new plan's samples from ``section_from_t`` (s) on
    (``section``; empty and None for ``STILL_VALID``), with the call's ``stats``.
    ``refinement_follows``: the new section is being refined by NPO, and the refined
    plan will be stored as ``version + 1`` (if no newer re-plan comes first)."""

    plan_id: str
    version: Annotated[int, Field(ge=1)]
    status: ReplanStatusName
    method: str | None = None
    section_from_t: float | None = None
    section: list[Sample] = []
    stats: Stats = {}
    refinement_follows: bool = False


class ErrorDetail(ResponseModel):
    """An error: ``code`` (one of :data:`ERROR_CODES`), a ``message``, the request
    ``field`` it concerns (a JSON path) and the ``request_id`` to quote."""

    code: str
    message: str
    field: str | None = None
    request_id: str | None = None


class ErrorBody(ResponseModel):
    """The body of every error response."""

    error: ErrorDetail
