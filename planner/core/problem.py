"""The planning problem: a scenario made ready to plan, and its validation.

:func:`build_problem` turns a decoded scenario into a :class:`PlanningProblem`
or a :class:`ProblemRejection` (status + message naming the field); it never
raises on bad input.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from rksp.dynamics.parameters import ParameterError, VehicleParameters
from rksp.dynamics.state import NX, PSI, THETA, U
from rksp.planner.core.outcome import PlanStatus
from rksp.planner.core.scenario import Scenario, ScenarioError, parse_scenario
from rksp.planner.core.validity import ValidityChecker


@dataclass(frozen=True)
class PlanningProblem:
    """A validated problem: scenario, vehicle, start state, and its validity checker."""

    scenario: Scenario
    vehicle: VehicleParameters
    start_state: np.ndarray
    checker: ValidityChecker

    @property
    def goal(self) -> np.ndarray:
        """Goal position (m)."""
        return self.scenario.goal_position

    @property
    def goal_radius(self) -> float:
        """Goal ball radius (m)."""
        return self.scenario.goal_radius


@dataclass(frozen=True)
class ProblemRejection:
    """Why a request cannot be planned: a status and a message naming the field."""

    status: PlanStatus
    message: str


def _start_state(scenario: Scenario) -> np.ndarray:
    x = np.zeros(NX)
    x[0:3] = scenario.start_position
    x[THETA], x[PSI], x[U] = scenario.start_pitch, scenario.start_yaw, scenario.start_speed
    return x


def _point_problem(field: str, point: np.ndarray, checker: ValidityChecker) -> str | None:
    if not checker.in_bounds(point)[0]:
        return f"{field}: {np.round(point, 3).tolist()} is outside bounds"
    if not checker.point_valid(point):
        distance = checker.distance(point)
        nearest = checker.nearest_obstacle(point)
        if distance <= 0.0:
            return f"{field}: inside obstacle {nearest!r}"
        return (f"{field}: within clearance {checker.clearance:g} m of obstacle"
                f" {nearest!r} (distance {distance:.3f} m)")
    return None


def build_problem(raw: Mapping[str, Any] | Scenario) -> PlanningProblem | ProblemRejection:
    """Validate a scenario (decoded JSON or parsed) and build the problem."""
    try:
        scenario = raw if isinstance(raw, Scenario) else parse_scenario(raw)
    except ScenarioError as err:
        return ProblemRejection(PlanStatus.INVALID_PROBLEM, str(err))
    try:
        vehicle = VehicleParameters.default().with_overrides(scenario.vehicle)
    except ParameterError as err:
        return ProblemRejection(PlanStatus.INVALID_PROBLEM, str(err))
    if abs(scenario.start_pitch) > vehicle.pitch_cmd_max:
        return ProblemRejection(PlanStatus.INVALID_START,
                                f"start.pitch: |{scenario.start_pitch:g}| rad exceeds the"
                                f" pitch limit {vehicle.pitch_cmd_max:.4f} rad")
    checker = ValidityChecker(scenario.obstacles, scenario.clearance, scenario.bounds_min,
                              scenario.bounds_max)
    reason = _point_problem("start.position", scenario.start_position, checker)
    if reason:
        return ProblemRejection(PlanStatus.INVALID_START, reason)
    reason = _point_problem("goal.position", scenario.goal_position, checker)
    if reason:
        return ProblemRejection(PlanStatus.INVALID_GOAL, reason)
    return PlanningProblem(scenario, vehicle, _start_state(scenario), checker)
