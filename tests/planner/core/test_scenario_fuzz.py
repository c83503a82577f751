"""Property: whatever a scenario holds, ``build_problem`` answers with a value, never raises.

Each example starts from a built-in scenario and applies a few random mutations
(a leaf or a whole subtree replaced by a random JSON value: huge, tiny and negative
numbers, 1e200, -0.0, integers beyond the float range, NaN, strings, lists, dicts,
None, booleans; a key deleted; a junk key added).  The answer must be a
``PlanningProblem`` or a ``Rejection`` that names the field, its message starting
with it.  Derandomized (the same examples on every run) and without a deadline, so
CI is deterministic; a few hundred examples take a few seconds.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rksp.planner.core.outcome import PlanStatus, Rejection
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import RANGES, builtin_names, builtin_scenario

BUILTIN = {name: builtin_scenario(name) for name in builtin_names()}

#: numbers that broke, or nearly broke, the parser or FCL before
SPECIAL = st.sampled_from([0, -0.0, 1e200, -1e200, 1e100, 1e-300, 5e-324, 10**400, -10**400,
                           2**63, 2**1024, float("nan"), float("inf"), float("-inf"), 1e6,
                           1e5, 1.0e6 + 1, 50, -1, 0.5, 2.0, 3.2])
NUMBERS = st.one_of(SPECIAL, st.integers(), st.floats(), st.floats(-2e3, 2e3))
LEAVES = st.one_of(NUMBERS, st.none(), st.booleans(), st.text(max_size=6),
                   st.sampled_from(["box", "sphere", "cylinder", "range", "position"]))
KEYS = st.one_of(st.sampled_from(["junk", "", "vehicle", "sensor", "velocity", "yaw", "speed",
                                  "pitch", "id", "radius", "m", "cruise_speed", "fov"]),
                 st.text(max_size=4))
JSON = st.recursive(LEAVES, lambda inner: st.lists(inner, max_size=4)
                    | st.dictionaries(KEYS, inner, max_size=4), max_leaves=8)
#: three numbers, so that the shape checks pass and the range checks are reached
VECTORS = st.lists(NUMBERS, min_size=3, max_size=3)
VALUES = st.one_of(JSON, VECTORS, NUMBERS)


def _mutate(data: st.DataObject, node: Any, root: bool = False) -> Any:
    """``node`` with one random change somewhere in it (in place where it is a container);
    the ``root`` itself is never replaced (see the test of whole documents)."""
    actions = ["descend"] * 5 + ([] if root else ["replace"]) + ["delete"]
    if isinstance(node, dict) and node:
        action = data.draw(st.sampled_from([*actions, "add"]))
    elif isinstance(node, list) and node:
        action = data.draw(st.sampled_from(actions))
    else:
        action = "replace"
    if action == "replace":   # a number mostly by another, to reach the range checks
        number = isinstance(node, int | float) and not isinstance(node, bool)
        return data.draw(st.one_of(NUMBERS, VALUES) if number else VALUES)
    if action == "add":
        node[data.draw(KEYS)] = data.draw(VALUES)
        return node
    key = data.draw(st.sampled_from(sorted(node)) if isinstance(node, dict)
                    else st.integers(0, len(node) - 1))
    if action == "delete":
        del node[key]
    else:
        node[key] = _mutate(data, node[key])
    return node


def _within_ranges(problem: PlanningProblem) -> bool:
    """Every position of an accepted problem within the position range."""
    sc = problem.scenario
    limit = RANGES["position"].high
    centres = [o.center for o in (*sc.obstacles, *sc.unknown_obstacles, *sc.moving_obstacles)]
    points = np.vstack([sc.bounds_min, sc.bounds_max, sc.start_position, sc.goal_position,
                        *centres])
    return bool(np.all(np.abs(points) <= limit))


@settings(max_examples=600, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(name=st.sampled_from(sorted(BUILTIN)), mutations=st.integers(1, 3), data=st.data())
def test_mutated_scenarios_give_a_problem_or_a_field_named_rejection(
        name: str, mutations: int, data: st.DataObject) -> None:
    raw: Any = copy.deepcopy(BUILTIN[name])
    for _ in range(mutations):
        raw = _mutate(data, raw, root=True)
    outcome = build_problem(raw)
    if isinstance(outcome, PlanningProblem):
        assert _within_ranges(outcome)
    else:
        _assert_named(outcome)


@settings(max_examples=100, derandomize=True, deadline=None, database=None)
@given(raw=VALUES)
def test_any_json_document_gives_a_field_named_rejection(raw: Any) -> None:
    _assert_named(build_problem(raw))


def _assert_named(outcome: object) -> None:
    assert isinstance(outcome, Rejection), outcome
    assert outcome.status in (PlanStatus.INVALID_PROBLEM, PlanStatus.INVALID_START,
                              PlanStatus.INVALID_GOAL)
    assert outcome.field, outcome
    assert outcome.message.startswith(f"{outcome.field}: ")
