"""Scenario JSON (docs/scenario-format.md) -> typed, validated dataclasses.

Every malformed input raises :class:`ScenarioError` with the JSON path of
the offending field and the reason (``obstacles[3].radius: must be
positive``).  Geometric validity (start inside bounds, clear of obstacles)
is the planning problem's job, reported as a status, not an exception.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import numpy as np

OBSTACLE_TYPES = ("box", "sphere", "cylinder")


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


def _get(obj: Mapping[str, Any], key: str, path: str) -> Any:
    if not isinstance(obj, Mapping):
        raise ScenarioError(path, "must be an object")
    if key not in obj:
        raise ScenarioError(f"{path}.{key}" if path else key, "is required")
    return obj[key]


def _number(value: Any, path: str, *, positive: bool = False, non_negative: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(path, f"must be a number, got {type(value).__name__}")
    number = float(value)
    if not math.isfinite(number):
        raise ScenarioError(path, "must be finite")
    if positive and number <= 0.0:
        raise ScenarioError(path, f"must be positive, got {number:g}")
    if non_negative and number < 0.0:
        raise ScenarioError(path, f"must be >= 0, got {number:g}")
    return number


def _vector(value: Any, path: str, *, positive: bool = False) -> np.ndarray:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 3:
        raise ScenarioError(path, "must be a list of 3 numbers")
    return np.array([_number(v, f"{path}[{i}]", positive=positive) for i, v in enumerate(value)])


def _optional(obj: Mapping[str, Any], key: str, default: float, path: str, **kw: bool) -> float:
    if key not in obj:
        return default
    return _number(obj[key], f"{path}.{key}" if path else key, **kw)


def parse_obstacle(raw: Any, path: str, *, moving: bool = False) -> Obstacle:
    """One obstacle object of the format; ``moving`` requires ``velocity``."""
    if not isinstance(raw, Mapping):
        raise ScenarioError(path, "must be an object")
    kind = _get(raw, "type", path)
    if kind not in OBSTACLE_TYPES:
        raise ScenarioError(f"{path}.type", f"must be one of {', '.join(OBSTACLE_TYPES)}")
    ident = str(raw.get("id", path))
    center = _vector(_get(raw, "center", path), f"{path}.center")
    velocity = (_vector(_get(raw, "velocity", path), f"{path}.velocity") if moving
                else np.zeros(3))
    if kind == "box":
        size = _vector(_get(raw, "size", path), f"{path}.size", positive=True)
        yaw = _optional(raw, "yaw", 0.0, path)
        return Obstacle(ident, kind, center, size=size, yaw=yaw, velocity=velocity)
    radius = _number(_get(raw, "radius", path), f"{path}.radius", positive=True)
    if kind == "sphere":
        return Obstacle(ident, kind, center, radius=radius, velocity=velocity)
    if moving:
        raise ScenarioError(f"{path}.type", "a moving obstacle must be a sphere or a box")
    height = _number(_get(raw, "height", path), f"{path}.height", positive=True)
    return Obstacle(ident, kind, center, radius=radius, height=height, velocity=velocity)


def _obstacle_list(raw: Mapping[str, Any], key: str, *, moving: bool = False
                   ) -> tuple[Obstacle, ...]:
    items = raw.get(key, [])
    if not isinstance(items, Sequence) or isinstance(items, str):
        raise ScenarioError(key, "must be a list")
    obstacles = tuple(parse_obstacle(o, f"{key}[{i}]", moving=moving)
                      for i, o in enumerate(items))
    seen: set[str] = set()
    for i, o in enumerate(obstacles):
        if o.id in seen:
            raise ScenarioError(f"{key}[{i}].id", f"duplicate id {o.id!r}")
        seen.add(o.id)
    return obstacles


def parse_scenario(raw: Any) -> Scenario:
    """Parse and validate a scenario object (the decoded JSON)."""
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
    sensor = raw.get("sensor", {})
    vehicle = raw.get("vehicle", {})
    if not isinstance(vehicle, Mapping):
        raise ScenarioError("vehicle", "must be an object of parameter overrides")
    return Scenario(
        name=str(raw.get("name", "unnamed")),
        description=str(raw.get("description", "")),
        bounds_min=bmin,
        bounds_max=bmax,
        start_position=_vector(_get(start, "position", "start"), "start.position"),
        start_yaw=_optional(start, "yaw", 0.0, "start"),
        start_pitch=_optional(start, "pitch", 0.0, "start"),
        start_speed=_optional(start, "speed", 1.54, "start", positive=True),
        goal_position=_vector(_get(goal, "position", "goal"), "goal.position"),
        goal_radius=_number(_get(goal, "radius", "goal"), "goal.radius", positive=True),
        obstacles=_obstacle_list(raw, "obstacles"),
        unknown_obstacles=_obstacle_list(raw, "unknown_obstacles"),
        moving_obstacles=_obstacle_list(raw, "moving_obstacles", moving=True),
        sensor_range=_optional(sensor, "range", 80.0, "sensor", positive=True),
        sensor_fov=_optional(sensor, "fov", math.radians(120.0), "sensor", positive=True),
        clearance=_optional(raw, "clearance", 0.0, "", non_negative=True),
        vehicle=dict(vehicle),
    )
