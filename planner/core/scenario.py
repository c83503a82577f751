"""Scenario JSON (docs/scenario-format.md) -> typed, validated dataclasses.

Every malformed input raises :class:`ScenarioError` with the JSON path of
the offending field and the reason (``obstacles[3].radius: must be
positive, got -2``), never another exception: wrong types, missing fields,
integers beyond the float range and numbers outside their physical range
alike.  The ranges (:data:`RANGES`) keep every number that reaches FCL,
CasADi or the compiled simulator far from overflow: obstacle centres at
1e200 m crash FCL's broad phase (SIGSEGV), taking the process with it.
Geometric validity (start inside bounds, clear of obstacles, reachable
speed) is the planning problem's job, reported as a status, not an
exception.  The optional ``current`` is parsed by ``current_format``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import numpy as np

from rksp.dynamics.current import STILL_WATER, CurrentField

OBSTACLE_TYPES = ("box", "sphere", "cylinder")


@dataclass(frozen=True)
class Range:
    """An accepted interval ``[low, high]`` of a number (``low`` excluded when
    ``open_low``), in ``unit``."""

    low: float
    high: float
    unit: str = ""
    open_low: bool = False

    def describe(self) -> str:
        """The rule as an error message states it (``must be within +-1000000 m``)."""
        unit = f" {self.unit}" if self.unit else ""
        if self.low == -self.high:
            return f"must be within +-{self.high:.15g}{unit}"
        low = "(" if self.open_low else "["
        return f"must be in {low}{self.low:.15g}, {self.high:.15g}]{unit}"

    def reason(self, number: float) -> str | None:
        """Why ``number`` is out of range, or None; the messages of the common cases
        (``must be positive``, ``must be >= 0``) are kept."""
        if self.open_low and self.low == 0.0 and number <= 0.0:
            return f"must be positive, got {number:g}"
        if not self.open_low and self.low == 0.0 and number < 0.0:
            return f"must be >= 0, got {number:g}"
        below = number <= self.low if self.open_low else number < self.low
        if below or number > self.high:
            return f"{self.describe()}, got {number:g}"
        return None


#: Accepted ranges per kind of number.  Positions (bounds, start, goal, obstacle
#: centres) within +-1000 km: beyond any AUV mission, and far below where FCL's
#: bounding volumes overflow; sizes, radii and heights up to 100 km; obstacle
#: velocity components up to 25 m/s (about 50 knots, a fast surface craft); yaws
#: finite within a full turn either way (both the [-pi, pi] and [0, 2 pi)
#: conventions); pitch within +-90 deg here (the vehicle's limit is the problem's
#: check); a start speed only positive here (the vehicle's top speed is the
#: problem's check); a sensor range up to 10 km and a full-cone field of view up
#: to 2 pi; a clearance up to 1 km; current components and speeds up to 10 m/s
#: (about 20 knots, beyond any tidal race).
RANGES: dict[str, Range] = {
    "position": Range(-1.0e6, 1.0e6, "m"),
    "size": Range(0.0, 1.0e5, "m", open_low=True),
    "velocity": Range(-25.0, 25.0, "m/s"),
    "yaw": Range(-2.0 * math.pi, 2.0 * math.pi, "rad"),
    "pitch": Range(-math.pi / 2, math.pi / 2, "rad"),
    "speed": Range(0.0, math.inf, "m/s", open_low=True),
    "sensor_range": Range(0.0, 1.0e4, "m", open_low=True),
    "fov": Range(0.0, 2.0 * math.pi, "rad", open_low=True),
    "clearance": Range(0.0, 1.0e3, "m"),
    "current": Range(-10.0, 10.0, "m/s"),
    "current_speed": Range(0.0, 10.0, "m/s"),
}


def builtin_names() -> tuple[str, ...]:
    """Names of the built-in scenarios (package data of ``rksp.planner``)."""
    folder = resources.files("rksp.planner").joinpath("scenarios")
    return tuple(sorted(f.name.removesuffix(".json") for f in folder.iterdir()
                        if f.name.endswith(".json")))


def builtin_scenario(name: str) -> dict[str, Any]:
    """The decoded JSON of the built-in scenario ``name``; ``KeyError`` naming the
    built-in ones when there is no such scenario."""
    if name not in builtin_names():
        raise KeyError(f"no built-in scenario {name!r} (built in: {', '.join(builtin_names())})")
    text = resources.files("rksp.planner").joinpath("scenarios", f"{name}.json").read_text(
        encoding="utf-8")
    decoded: dict[str, Any] = json.loads(text)
    return decoded


class ScenarioError(ValueError):
    """A scenario field is missing, of the wrong type or out of range."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.path = path
        self.reason = reason


@dataclass(frozen=True)
class Obstacle:
    """A box (full edge lengths ``size``, ``yaw`` about the vertical), a sphere
    (``radius``) or a vertical cylinder (``radius``, full ``height``); metres,
    radians.  ``velocity`` (m/s, NED) is non-zero for moving obstacles, whose
    ``center`` is then the position at t = 0."""

    id: str
    type: str
    center: np.ndarray
    size: np.ndarray = field(default_factory=lambda: np.zeros(3))
    radius: float = 0.0
    height: float = 0.0
    yaw: float = 0.0
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def moved(self, t: float) -> Obstacle:
        """The obstacle at time ``t`` (s) under constant velocity."""
        return Obstacle(self.id, self.type, self.center + self.velocity * t, self.size,
                        self.radius, self.height, self.yaw, self.velocity)


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario; positions in NED metres, angles in radians."""

    name: str
    bounds_min: np.ndarray
    bounds_max: np.ndarray
    start_position: np.ndarray
    start_yaw: float
    start_pitch: float
    start_speed: float
    goal_position: np.ndarray
    goal_radius: float
    obstacles: tuple[Obstacle, ...]
    unknown_obstacles: tuple[Obstacle, ...]
    moving_obstacles: tuple[Obstacle, ...]
    sensor_range: float
    sensor_fov: float
    clearance: float
    vehicle: Mapping[str, float]
    description: str = ""
    current: CurrentField = STILL_WATER


def _get(obj: Mapping[str, Any], key: str, path: str) -> Any:
    if not isinstance(obj, Mapping):
        raise ScenarioError(path, "must be an object")
    if key not in obj:
        raise ScenarioError(f"{path}.{key}" if path else key, "is required")
    return obj[key]


def _section(raw: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    """An optional object of the scenario (``sensor``, ``vehicle``), empty when absent."""
    section = raw.get(key, {})
    if not isinstance(section, Mapping):
        raise ScenarioError(key, f"must be an object, got {type(section).__name__}")
    return section


def _text(obj: Mapping[str, Any], key: str, default: str, path: str) -> str:
    value = obj.get(key, default)
    if not isinstance(value, str):
        raise ScenarioError(f"{path}.{key}" if path else key,
                            f"must be a string, got {type(value).__name__}")
    return value


def _number(value: Any, path: str, kind: str) -> float:
    """``value`` as a float in the range of ``kind`` (a key of :data:`RANGES`)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(path, f"must be a number, got {type(value).__name__}")
    try:
        number = float(value)
    except OverflowError:
        rule = RANGES[kind].describe() if math.isfinite(RANGES[kind].high) else "must be finite"
        raise ScenarioError(path, f"{rule}, got an integer beyond the float range") from None
    if not math.isfinite(number):
        raise ScenarioError(path, f"must be finite, got {number}")
    reason = RANGES[kind].reason(number)
    if reason:
        raise ScenarioError(path, reason)
    return number


def _vector(value: Any, path: str, kind: str = "position") -> np.ndarray:
    if not isinstance(value, Sequence) or isinstance(value, str | bytes) or len(value) != 3:
        raise ScenarioError(path, "must be a list of 3 numbers")
    return np.array([_number(v, f"{path}[{i}]", kind) for i, v in enumerate(value)])


def _optional(obj: Mapping[str, Any], key: str, default: float, path: str, kind: str) -> float:
    if key not in obj:
        return default
    return _number(obj[key], f"{path}.{key}" if path else key, kind)


def parse_obstacle(raw: Any, path: str, *, moving: bool = False) -> Obstacle:
    """One obstacle object of the format; ``moving`` requires ``velocity``."""
    if not isinstance(raw, Mapping):
        raise ScenarioError(path, "must be an object")
    kind = _get(raw, "type", path)
    if not isinstance(kind, str) or kind not in OBSTACLE_TYPES:
        raise ScenarioError(f"{path}.type", f"must be one of {', '.join(OBSTACLE_TYPES)}")
    ident = _text(raw, "id", path, path)
    center = _vector(_get(raw, "center", path), f"{path}.center")
    velocity = (_vector(_get(raw, "velocity", path), f"{path}.velocity", "velocity") if moving
                else np.zeros(3))
    if kind == "box":
        size = _vector(_get(raw, "size", path), f"{path}.size", "size")
        yaw = _optional(raw, "yaw", 0.0, path, "yaw")
        return Obstacle(ident, kind, center, size=size, yaw=yaw, velocity=velocity)
    radius = _number(_get(raw, "radius", path), f"{path}.radius", "size")
    if kind == "sphere":
        return Obstacle(ident, kind, center, radius=radius, velocity=velocity)
    if moving:
        raise ScenarioError(f"{path}.type", "a moving obstacle must be a sphere or a box")
    height = _number(_get(raw, "height", path), f"{path}.height", "size")
    return Obstacle(ident, kind, center, radius=radius, height=height, velocity=velocity)


def _obstacle_list(raw: Mapping[str, Any], key: str, *, moving: bool = False
                   ) -> tuple[Obstacle, ...]:
    items = raw.get(key, [])
    if not isinstance(items, Sequence) or isinstance(items, str | bytes):
        raise ScenarioError(key, "must be a list")
    obstacles = tuple(parse_obstacle(o, f"{key}[{i}]", moving=moving)
                      for i, o in enumerate(items))
    seen: set[str] = set()
    for i, o in enumerate(obstacles):
        if o.id in seen:
            raise ScenarioError(f"{key}[{i}].id", f"duplicate id {o.id!r}")
        seen.add(o.id)
    return obstacles


def _vehicle(raw: Mapping[str, Any]) -> dict[str, Any]:
    """The vehicle overrides; their values are checked by ``VehicleParameters``."""
    vehicle = raw.get("vehicle", {})
    if not isinstance(vehicle, Mapping):
        raise ScenarioError("vehicle", "must be an object of parameter overrides")
    if not all(isinstance(name, str) for name in vehicle):
        raise ScenarioError("vehicle", "parameter names must be strings")
    return dict(vehicle)


def parse_scenario(raw: Any) -> Scenario:
    """Parse and validate a scenario object (the decoded JSON).

    Raises
    ------
    ScenarioError
        The first malformed field: its JSON path and the reason.
    """
    if not isinstance(raw, Mapping):
        raise ScenarioError("scenario", "must be a JSON object")
    bounds = _get(raw, "bounds", "")
    bmin = _vector(_get(bounds, "min", "bounds"), "bounds.min")
    bmax = _vector(_get(bounds, "max", "bounds"), "bounds.max")
    for i in range(3):
        if bmax[i] <= bmin[i]:
            raise ScenarioError(f"bounds.max[{i}]", "must exceed bounds.min")
    start = _get(raw, "start", "")
    goal = _get(raw, "goal", "")
    sensor = _section(raw, "sensor")
    # here, not at the top: current_format builds on this module's ScenarioError and checks
    from rksp.planner.core.current_format import parse_current
    return Scenario(
        name=_text(raw, "name", "unnamed", ""),
        description=_text(raw, "description", "", ""),
        bounds_min=bmin,
        bounds_max=bmax,
        start_position=_vector(_get(start, "position", "start"), "start.position"),
        start_yaw=_optional(start, "yaw", 0.0, "start", "yaw"),
        start_pitch=_optional(start, "pitch", 0.0, "start", "pitch"),
        start_speed=_optional(start, "speed", 1.54, "start", "speed"),
        goal_position=_vector(_get(goal, "position", "goal"), "goal.position"),
        goal_radius=_number(_get(goal, "radius", "goal"), "goal.radius", "size"),
        obstacles=_obstacle_list(raw, "obstacles"),
        unknown_obstacles=_obstacle_list(raw, "unknown_obstacles"),
        moving_obstacles=_obstacle_list(raw, "moving_obstacles", moving=True),
        sensor_range=_optional(sensor, "range", 80.0, "sensor", "sensor_range"),
        sensor_fov=_optional(sensor, "fov", math.radians(120.0), "sensor", "fov"),
        clearance=_optional(raw, "clearance", 0.0, "", "clearance"),
        vehicle=_vehicle(raw),
        current=parse_current(raw["current"], "current") if "current" in raw else STILL_WATER,
    )
