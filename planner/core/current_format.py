"""The scenario's optional ``current`` field -> a :class:`~rksp.dynamics.current.CurrentField`.

Three forms (docs/scenario-format.md, "Current"): ``uniform`` (one NED velocity),
``depth_profile`` (layers of speed and direction, linear in depth between them) and
``grid`` (NED velocities at the nodes of a regular grid, trilinear in between).  Every
velocity component is within ``RANGES["current"]`` (+-10 m/s) and every number finite;
a malformed field raises :class:`~rksp.planner.core.scenario.ScenarioError` with its
JSON path, as the rest of the format does.  A grid holds up to
:data:`MAX_GRID_NODES` nodes, so its velocities are checked by type in one pass and
by range as one array; the first offender is then reported by its path.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rksp.dynamics.current import CurrentField, DepthProfile, GriddedCurrent, UniformCurrent
from rksp.planner.core.scenario import RANGES, ScenarioError, _get, _number, _vector

CURRENT_TYPES = ("uniform", "depth_profile", "grid")
#: the most layers of a depth profile
MAX_LAYERS = 1000
#: the most nodes of a grid (each 3 velocity components)
MAX_GRID_NODES = 200_000
AXES = ("north", "east", "depth")


def _is_list(value: Any) -> bool:
    return isinstance(value, Sequence) and not isinstance(value, str | bytes)


def parse_current(raw: Any, path: str = "current") -> CurrentField:
    """The current object at ``path`` of a scenario.

    Raises
    ------
    ScenarioError
        The first malformed field: its JSON path and the reason.
    """
    if not isinstance(raw, Mapping):
        raise ScenarioError(path, "must be an object")
    kind = _get(raw, "type", path)
    if not isinstance(kind, str) or kind not in CURRENT_TYPES:
        raise ScenarioError(f"{path}.type", f"must be one of {', '.join(CURRENT_TYPES)}")
    if kind == "uniform":
        velocity = _vector(_get(raw, "velocity", path), f"{path}.velocity", "current")
        return UniformCurrent((float(velocity[0]), float(velocity[1]), float(velocity[2])))
    if kind == "depth_profile":
        return _depth_profile(_get(raw, "layers", path), f"{path}.layers")
    return _grid(raw, path)


def _depth_profile(layers: Any, path: str) -> DepthProfile:
    """``layers``: 1 to :data:`MAX_LAYERS` objects of ``depth`` (m, strictly increasing),
    ``speed`` (m/s, >= 0) and ``direction`` (rad, the way the water flows, clockwise
    from north)."""
    if not _is_list(layers) or not layers:
        raise ScenarioError(path, "must be a non-empty list of layers")
    if len(layers) > MAX_LAYERS:
        raise ScenarioError(path, f"must have at most {MAX_LAYERS} layers, got {len(layers)}")
    depths: list[float] = []
    velocities: list[tuple[float, float, float]] = []
    for i, layer in enumerate(layers):
        here = f"{path}[{i}]"
        depth = _number(_get(layer, "depth", here), f"{here}.depth", "position")
        if depths and depth <= depths[-1]:
            raise ScenarioError(f"{here}.depth", f"must exceed {path}[{i - 1}].depth "
                                f"({depths[-1]:g}), got {depth:g}")
        speed = _number(_get(layer, "speed", here), f"{here}.speed", "current_speed")
        direction = _number(_get(layer, "direction", here), f"{here}.direction", "yaw")
        depths.append(depth)
        velocities.append((speed * math.cos(direction), speed * math.sin(direction), 0.0))
    return DepthProfile(tuple(depths), tuple(velocities))


def _grid_shape(velocity: Any, path: str) -> tuple[int, int, int]:
    """The node counts (nn, ne, nd) of the nested ``velocity`` lists, read along their
    first elements; each at least 2, their product at most :data:`MAX_GRID_NODES`."""
    shape: list[int] = []
    node, here = velocity, path
    for axis in AXES:
        if not _is_list(node) or len(node) < 2:
            raise ScenarioError(here, f"must be a list of at least 2 nodes along {axis}")
        shape.append(len(node))
        node, here = node[0], f"{here}[0]"
    nodes = shape[0] * shape[1] * shape[2]
    if nodes > MAX_GRID_NODES:
        raise ScenarioError(path, f"must have at most {MAX_GRID_NODES} nodes, got "
                            f"{shape[0]} x {shape[1]} x {shape[2]} = {nodes}")
    return shape[0], shape[1], shape[2]


def _grid_velocities(velocity: Any, path: str, shape: tuple[int, int, int]) -> np.ndarray:
    """The nested ``velocity`` lists as an (nn, ne, nd, 3) array, checked node by node
    for shape and type, then as an array for range."""
    nn, ne, nd = shape
    triples: list[Sequence[Any]] = []
    for i, plane in enumerate(velocity):
        if not _is_list(plane) or len(plane) != ne:
            raise ScenarioError(f"{path}[{i}]", f"must be a list of {ne} lists, as {path}[0]")
        for j, row in enumerate(plane):
            if not _is_list(row) or len(row) != nd:
                raise ScenarioError(f"{path}[{i}][{j}]",
                                    f"must be a list of {nd} nodes, as {path}[0][0]")
            for k, node in enumerate(row):
                if not _is_list(node) or len(node) != 3:
                    raise ScenarioError(f"{path}[{i}][{j}][{k}]", "must be a list of 3 numbers")
                for c, number in enumerate(node):
                    if isinstance(number, bool) or not isinstance(number, int | float):
                        _number(number, f"{path}[{i}][{j}][{k}][{c}]", "current")
                triples.append(node)
    try:
        values = np.array(triples, dtype=float).reshape(nn, ne, nd, 3)
        rule = RANGES["current"]
        bad = np.argwhere(~(np.isfinite(values) & (values >= rule.low) & (values <= rule.high)))
    except OverflowError:   # an integer beyond the float range: find it one by one
        values = np.zeros((nn, ne, nd, 3))
        bad = np.argwhere(np.ones_like(values, dtype=bool))
    for index in bad:
        i, j, k, c = (int(n) for n in index)
        _number(velocity[i][j][k][c], f"{path}[{i}][{j}][{k}][{c}]", "current")
    return values


def _grid(raw: Mapping[str, Any], path: str) -> GriddedCurrent:
    """``origin`` (m), ``spacing`` (m, > 0) and ``velocity`` (m/s) nested (nn, ne, nd, 3)."""
    origin = _vector(_get(raw, "origin", path), f"{path}.origin")
    spacing = _vector(_get(raw, "spacing", path), f"{path}.spacing", "size")
    velocity = _get(raw, "velocity", path)
    shape = _grid_shape(velocity, f"{path}.velocity")
    values = _grid_velocities(velocity, f"{path}.velocity", shape)
    return GriddedCurrent((float(origin[0]), float(origin[1]), float(origin[2])),
                          (float(spacing[0]), float(spacing[1]), float(spacing[2])),
                          shape, values)
