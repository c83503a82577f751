"""The scenario's ``current`` field: each form parsed, each malformed field named by its
exact JSON path, still water when absent, and the documented examples parse."""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import re
import time
from pathlib import Path

import numpy as np
import pytest

from rksp.dynamics.current import STILL_WATER, DepthProfile, GriddedCurrent, UniformCurrent
from rksp.planner.core.current_format import MAX_GRID_NODES, parse_current
from rksp.planner.core.scenario import Scenario, ScenarioError, builtin_scenario, parse_scenario

DOCS = Path(__file__).resolve().parents[3] / "docs" / "scenario-format.md"
HUGE = 10**400   # an integer beyond the float range


def _with_current(current: object) -> dict:
    raw = copy.deepcopy(builtin_scenario("open-water"))
    raw["current"] = current
    return raw


def _grid(nn: int = 3, ne: int = 2, nd: int = 4) -> dict:
    velocity = [[[[0.1 * i, 0.01 * j, 0.001 * k] for k in range(nd)] for j in range(ne)]
                for i in range(nn)]
    return {"type": "grid", "origin": [10.0, -20.0, 0.0], "spacing": [50.0, 40.0, 5.0],
            "velocity": velocity}


def _layers(*depths: float) -> dict:
    return {"type": "depth_profile",
            "layers": [{"depth": d, "speed": 0.5, "direction": 0.0} for d in depths]}


def test_no_current_field_is_still_water() -> None:
    scenario = parse_scenario(builtin_scenario("open-water"))
    assert scenario.current is STILL_WATER
    assert dataclasses.fields(Scenario)[-1].name == "current"


def test_a_uniform_current() -> None:
    scenario = parse_scenario(_with_current({"type": "uniform", "velocity": [0.3, -0.2, 0]}))
    assert scenario.current == UniformCurrent((0.3, -0.2, 0.0))


def test_a_depth_profile_flows_towards_its_direction_clockwise_from_north() -> None:
    raw = {"type": "depth_profile", "layers": [
        {"depth": 0.0, "speed": 0.5, "direction": math.pi / 2},
        {"depth": 30.0, "speed": 1.0, "direction": math.pi},
    ]}
    field = parse_current(raw)
    assert isinstance(field, DepthProfile)
    assert field.depths == (0.0, 30.0)
    assert np.allclose(field.at(np.array([0.0, 0.0, 0.0])), [0.0, 0.5, 0.0], atol=1e-12)
    assert np.allclose(field.at(np.array([0.0, 0.0, 30.0])), [-1.0, 0.0, 0.0], atol=1e-12)


def test_a_grid_is_nested_north_east_depth() -> None:
    field = parse_current(_grid())
    assert isinstance(field, GriddedCurrent)
    assert field.shape == (3, 2, 4)
    node = np.array([10.0, -20.0, 0.0]) + np.array([2, 1, 3]) * np.array([50.0, 40.0, 5.0])
    assert np.allclose(field.at(node), [0.2, 0.01, 0.003])


def test_the_documented_examples_parse() -> None:
    section = DOCS.read_text(encoding="utf-8").split("### Current", 1)[1]
    examples = re.findall(r"```json\n(.*?)```", section, flags=re.S)
    kinds = [parse_current(json.loads(text)).kind for text in examples]
    assert kinds == ["uniform", "depth_profile", "grid"]


@pytest.mark.parametrize(("current", "message"), [
    ([1, 2, 3], "current: must be an object"),
    ({"velocity": [0, 0, 0]}, "current.type: is required"),
    ({"type": "tidal"}, "current.type: must be one of uniform, depth_profile, grid"),
    ({"type": "uniform"}, "current.velocity: is required"),
    ({"type": "uniform", "velocity": [1, 2]}, "current.velocity: must be a list of 3 numbers"),
    ({"type": "uniform", "velocity": [0, 11, 0]},
     "current.velocity[1]: must be within +-10 m/s, got 11"),
    ({"type": "uniform", "velocity": [0, True, 0]},
     "current.velocity[1]: must be a number, got bool"),
    ({"type": "uniform", "velocity": [HUGE, 0, 0]}, "current.velocity[0]: must be within"),
    ({"type": "depth_profile", "layers": []},
     "current.layers: must be a non-empty list of layers"),
    (_layers(*range(1001)), "current.layers: must have at most 1000 layers, got 1001"),
    (_layers(0, 12, 10),
     "current.layers[2].depth: must exceed current.layers[1].depth (12), got 10"),
    (_layers(0, 0), "current.layers[1].depth: must exceed current.layers[0].depth (0), got 0"),
    ({"type": "depth_profile", "layers": [{"depth": 0, "speed": -0.1, "direction": 0}]},
     "current.layers[0].speed: must be >= 0, got -0.1"),
    ({"type": "depth_profile", "layers": [{"depth": 0, "speed": 12, "direction": 0}]},
     "current.layers[0].speed: must be in [0, 10] m/s, got 12"),
    ({"type": "depth_profile", "layers": [{"depth": 0, "speed": 1}]},
     "current.layers[0].direction: is required"),
    ({"type": "depth_profile", "layers": [{"depth": 0, "speed": 1, "direction": 7}]},
     "current.layers[0].direction: must be within +-6.28318530717959 rad, got 7"),
    ({"type": "depth_profile", "layers": ["deep"]}, "current.layers[0]: must be an object"),
])
def test_malformed_uniform_and_profile_currents_name_their_path(current: object,
                                                                message: str) -> None:
    with pytest.raises(ScenarioError) as err:
        parse_scenario(_with_current(current))
    assert str(err.value).startswith(message)
    assert err.value.path == message.split(":", 1)[0]


def _grid_with(path: list, value: object) -> dict:
    raw = _grid(3, 2, 4)
    node = raw
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return raw


@pytest.mark.parametrize(("path", "value", "message"), [
    (["origin"], [0, 0], "current.origin: must be a list of 3 numbers"),
    (["spacing", 2], 0.0, "current.spacing[2]: must be positive, got 0"),
    (["velocity"], [[[[0, 0, 0]] * 2] * 2], "current.velocity: must be a list of at least 2"
                                             " nodes along north"),
    (["velocity", 0], [[[0, 0, 0]] * 4], "current.velocity[0]: must be a list of at least 2"
                                          " nodes along east"),
    (["velocity", 0, 0], [[0, 0, 0]], "current.velocity[0][0]: must be a list of at least 2"
                                      " nodes along depth"),
    (["velocity", 2], [[[0, 0, 0]] * 4], "current.velocity[2]: must be a list of 2 lists"),
    (["velocity", 1, 1], [[0, 0, 0]] * 3, "current.velocity[1][1]: must be a list of 4 nodes"),
    (["velocity", 1, 0, 3], [1, 2], "current.velocity[1][0][3]: must be a list of 3 numbers"),
    (["velocity", 1, 0, 3], "abc", "current.velocity[1][0][3]: must be a list of 3 numbers"),
    (["velocity", 0, 1, 0, 2], 12, "current.velocity[0][1][0][2]: must be within +-10 m/s,"
                                   " got 12"),
    (["velocity", 2, 1, 2, 0], "1", "current.velocity[2][1][2][0]: must be a number, got str"),
    (["velocity", 2, 1, 2, 1], False, "current.velocity[2][1][2][1]: must be a number, got"
                                      " bool"),
    (["velocity", 1, 1, 1, 1], math.nan, "current.velocity[1][1][1][1]: must be finite"),
    (["velocity", 0, 0, 1, 0], HUGE, "current.velocity[0][0][1][0]: must be within +-10 m/s,"
                                     " got an integer beyond the float range"),
])
def test_malformed_grids_name_their_path(path: list, value: object, message: str) -> None:
    with pytest.raises(ScenarioError) as err:
        parse_scenario(_with_current(_grid_with(path, value)))
    assert str(err.value).startswith(message)


def test_a_grid_of_too_many_nodes_is_rejected_before_it_is_read() -> None:
    row = [[0.0, 0.0, 0.0]] * 2
    plane = [row] * (MAX_GRID_NODES // 4 + 1)
    raw = {"type": "grid", "origin": [0, 0, 0], "spacing": [1, 1, 1], "velocity": [plane, plane]}
    with pytest.raises(ScenarioError) as err:
        parse_current(raw)
    assert str(err.value).startswith(f"current.velocity: must have at most {MAX_GRID_NODES}")


def test_the_largest_grid_parses_in_well_under_two_seconds() -> None:
    nn, ne, nd = 100, 100, MAX_GRID_NODES // 10_000
    velocity = np.random.default_rng(0).uniform(-9.9, 9.9, size=(nn, ne, nd, 3)).tolist()
    raw = {"type": "grid", "origin": [0, 0, 0], "spacing": [10, 10, 2], "velocity": velocity}
    begun = time.perf_counter()
    field = parse_current(raw)
    assert time.perf_counter() - begun < 2.0
    assert isinstance(field, GriddedCurrent) and field.shape == (nn, ne, nd)
    assert np.array_equal(field.values, np.array(velocity))
