"""``rksp validate``: check a scenario and name every problem, one per line.

Three passes, each reporting all it finds (``field.path: reason``):

1. structure, against the service's wire model of a scenario
   (:class:`rksp_client.types.Scenario`; pydantic collects every error: types,
   ranges, list lengths, unknown obstacle types).  Unknown keys are warnings, not
   problems: the planner ignores them (docs/scenario-format.md) but the service
   refuses them (422), so a file that has them cannot be sent as it is;
2. the rules the wire model does not hold and the planner's parser does: every axis of
   the bounds, every duplicate id, then the parser's own verdict
   (:func:`rksp.planner.core.scenario.parse_scenario`: a depth profile's order, a
   grid's shape) when it finds something the first two did not;
3. only on a scenario that passes both, the planning problem's checks
   (:mod:`rksp.planner.core.problem`): the vehicle overrides, the start's pitch and
   speed, the start *and* the goal each inside the bounds' margin and clear of the
   obstacles, and the goal's reachability in the current.  As a last guard,
   :func:`~rksp.planner.core.problem.build_problem` itself: a scenario it refuses is
   never called valid.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from rksp.dynamics.parameters import ParameterError, VehicleParameters
from rksp.planner.core.objective import Objective
from rksp.planner.core.outcome import Rejection
from rksp.planner.core.problem import (
    build_problem,
    current_problem,
    point_problem,
    start_motion_problem,
)
from rksp.planner.core.scenario import Scenario, ScenarioError, parse_scenario
from rksp.planner.core.validity import ValidityChecker
from rksp.service.cli_common import EXIT_BAD_INPUT, EXIT_OK, CliError, read_scenario

OBSTACLE_LISTS = ("obstacles", "unknown_obstacles", "moving_obstacles")


def json_path(raw: Any, loc: Sequence[int | str]) -> str:
    """Pydantic's error location as the JSON path of ``raw`` (``obstacles[3].center[0]``);
    the tag of a discriminated union (``sphere`` in ``('obstacles', 0, 'sphere',
    'radius')``), which is no key of the input, is left out."""
    path, node = "", raw
    for part in loc:
        if isinstance(part, int):
            path += f"[{part}]"
            node = node[part] if isinstance(node, list) and -len(node) <= part < len(node) \
                else None
            continue
        if isinstance(node, dict) and part not in node and node.get("type") == part:
            continue
        path += f".{part}" if path else part
        node = node.get(part) if isinstance(node, dict) else None
    return path or "scenario"


def wire_problems(raw: dict[str, Any]) -> tuple[list[str], list[str]]:
    """Pass 1: (problems, warnings) of ``raw`` against the wire model."""
    from pydantic import ValidationError

    from rksp_client.types import Scenario as WireScenario

    try:
        WireScenario.model_validate(raw)
    except ValidationError as err:
        problems, warnings = [], []
        for e in err.errors():
            path = json_path(raw, e["loc"])
            if e["type"] == "extra_forbidden":
                warnings.append(f"{path}: unknown field (the planner ignores it; the"
                                " service refuses it)")
            elif e["type"] == "missing":
                problems.append(f"{path}: required")
            else:
                problems.append(f"{path}: {e['msg']}, got {_shown(e['input'])}")
        return problems, warnings
    return [], []


def rule_problems(raw: dict[str, Any]) -> list[str]:
    """Pass 2's own rules: each axis of the bounds, each duplicate id of each list."""
    problems = []
    bounds = raw.get("bounds")
    low, high = (bounds.get("min"), bounds.get("max")) if isinstance(bounds, dict) \
        else (None, None)
    if isinstance(low, list) and isinstance(high, list) and len(low) == len(high) == 3:
        problems += [f"bounds.max[{i}]: must exceed bounds.min[{i}] ({low[i]:g}), got"
                     f" {high[i]:g}" for i in range(3)
                     if _number(low[i]) and _number(high[i]) and high[i] <= low[i]]
    for key in OBSTACLE_LISTS:
        items = raw.get(key)
        seen: set[str] = set()
        for i, ob in enumerate(items if isinstance(items, list) else []):
            ident = ob.get("id") if isinstance(ob, dict) else None
            if isinstance(ident, str) and ident in seen:
                problems.append(f"{key}[{i}].id: duplicate id {ident!r}")
            if isinstance(ident, str):
                seen.add(ident)
    return problems


def _shown(value: Any, most: int = 60) -> str:
    """``repr(value)``, cut to ``most`` characters."""
    text = repr(value)
    return text if len(text) <= most else text[:most - 3] + "..."


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def parser_problem(raw: dict[str, Any], found: Sequence[str]) -> list[str]:
    """Pass 2's parser verdict, when it names a field not reported yet."""
    try:
        parse_scenario(raw)
    except ScenarioError as err:
        reported = [p.split(": ", 1)[0] for p in found]
        if not any(path.startswith(err.path) for path in reported):
            return [str(err)]
    return []


def problem_checks(scenario: Scenario) -> list[str]:
    """Pass 3: the planning problem's checks, each on its own."""
    try:
        vehicle = VehicleParameters.default().with_overrides(scenario.vehicle)
    except ParameterError as err:
        return [f"vehicle.{err.field}: {err.reason}"]
    problems = []
    motion = start_motion_problem(scenario, vehicle)
    if motion is not None:
        problems.append(motion.message)
    checker = ValidityChecker(scenario.obstacles, scenario.clearance, scenario.bounds_min,
                              scenario.bounds_max)
    for name, point in (("start", scenario.start_position), ("goal", scenario.goal_position)):
        reason = point_problem(point, checker)
        if reason:
            problems.append(f"{name}.position: {reason}")
    if not problems and not scenario.current.is_still:
        reason = current_problem(scenario, vehicle, Objective())
        if reason:
            problems.append(f"current: {reason}")
    return problems


def scenario_problems(raw: Any) -> tuple[list[str], list[str]]:
    """Every problem of the scenario ``raw`` (decoded JSON), and the warnings."""
    if not isinstance(raw, dict):
        return [f"scenario: must be a JSON object, got {type(raw).__name__}"], []
    problems, warnings = wire_problems(raw)
    problems += rule_problems(raw)
    problems += parser_problem(raw, problems)
    if problems:
        return problems, warnings
    problems = problem_checks(parse_scenario(raw))
    built = build_problem(raw)
    if not problems and isinstance(built, Rejection):
        problems.append(built.message)
    return problems, warnings


def summary(raw: dict[str, Any]) -> str:
    """One line on a valid scenario: its name, obstacles and the start-goal distance."""
    scenario = parse_scenario(raw)
    distance = float(np.linalg.norm(scenario.goal_position - scenario.start_position))
    return (f"valid: {scenario.name!r}, {len(scenario.obstacles)} known obstacles,"
            f" {len(scenario.unknown_obstacles)} hidden, {len(scenario.moving_obstacles)}"
            f" moving; start to goal {distance:.0f} m"
            + ("" if scenario.current.is_still else ", in a current"))


def run_validate(source: str) -> int:
    """``rksp validate``: the warnings and every problem on stderr (``rksp: SOURCE:
    field: reason``), then their count (exit 2); or the summary on stdout (exit 0)."""
    raw = read_scenario(source)
    try:
        problems, warnings = scenario_problems(raw)
    except ImportError as err:
        raise CliError(f"rksp validate needs the rksp-client distribution (the wire types):"
                       f" pip install ./clients ({err})") from None
    for line in warnings:
        print(f"rksp: {source}: warning: {line}", file=sys.stderr)
    for line in problems:
        print(f"rksp: {source}: {line}", file=sys.stderr)
    if problems:
        print(f"rksp: {source}: {len(problems)} problem{'s' * (len(problems) > 1)}",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"{source}: {summary(raw)}")
    return EXIT_OK
