"""The planning problem: a scenario made ready to plan, and its validation.

:func:`build_problem` turns a decoded scenario into a :class:`PlanningProblem`
or a :class:`~rksp.planner.core.outcome.Rejection` (status, field and reason);
it never raises on bad input.  The problem's :class:`Goal` is the region a
plan must end in (OMPL's goal region), optionally with a heading.

Beyond the format's ranges, a problem needs a start speed the vehicle can
fly (at most its steady speed at full thrust) and a start and a goal at least
:data:`BOUNDS_MARGIN` inside the bounds (0.5 m horizontally, 2 m in depth), where
every stage can work.  In a current, the goal must not be out of the vehicle's
reach against it (:mod:`rksp.planner.core.reachability`, a conservative check:
``INVALID_GOAL`` on field ``current`` at once, rather than a search that
spends its whole budget).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rksp.dynamics.current import CurrentField, relative_velocity
from rksp.dynamics.parameters import ParameterError, VehicleParameters
from rksp.dynamics.state import NX, PSI, THETA, VELOCITY, U
from rksp.planner.core.objective import Objective, ObjectiveKind, objective_problem
from rksp.planner.core.outcome import PlanStatus, Rejection
from rksp.planner.core.reachability import goal_reachable
from rksp.planner.core.scenario import Scenario, ScenarioError, parse_scenario
from rksp.planner.core.validity import ValidityChecker

#: m the start and the goal must lie inside the bounds, per axis (x, y, z): the band
#: every stage works in.  Horizontally NPO's 0.5 m: the OCP holds every node, the
#: pinned start node too, 0.5 m inside (``ocp.BOUND_MARGIN``), so a start closer
#: fails every refinement.  In depth RKP's 2 m: the steer holds its depth command
#: 2 m inside (``Steer.depth_margin``), so a small goal ball centred closer to the
#: surface or the depth bound is out of its reach (APPROXIMATE), and a start on the
#: depth bound grew no edge at all (TIMEOUT).
BOUNDS_MARGIN = np.array([0.5, 0.5, 2.0])


@dataclass(frozen=True)
class Goal:
    """A ball (``position`` m, ``radius`` m) to end in; with a ``heading`` (rad), the
    vehicle's yaw must also be within ``heading_tolerance`` (rad) of it there."""

    position: np.ndarray
    radius: float
    heading: float | None = None
    heading_tolerance: float = 0.8

    def reached(self, states: np.ndarray) -> np.ndarray:
        """Per state (N, >= 6), whether it is in the goal (position and heading)."""
        inside = np.linalg.norm(states[:, :3] - self.position, axis=1) <= self.radius
        if self.heading is not None:
            off = np.angle(np.exp(1j * (states[:, PSI] - self.heading)))
            inside &= np.abs(off) <= self.heading_tolerance
        return inside

    def contains(self, position: np.ndarray) -> bool:
        """Whether ``position`` (3) m lies in the goal ball (heading not considered)."""
        return bool(np.linalg.norm(position[:3] - self.position) <= self.radius)

    def approach_point(self, distance: float) -> np.ndarray | None:
        """The point ``distance`` m before the goal along its heading (None without one)."""
        if self.heading is None:
            return None
        return self.position - distance * np.array([np.cos(self.heading),
                                                    np.sin(self.heading), 0.0])


@dataclass(frozen=True)
class PlanningProblem:
    """A validated problem: scenario, vehicle, start state, its validity checker, and the
    objective.  The vehicle's ``cruise_speed`` is the objective's planning speed (m/s
    through the water), the speed every stage flies."""

    scenario: Scenario
    vehicle: VehicleParameters
    start_state: np.ndarray
    checker: ValidityChecker
    objective: Objective = field(default_factory=Objective)

    @property
    def current(self) -> CurrentField:
        """The water's motion (the scenario's ``current``; still water without one)."""
        return self.scenario.current

    @property
    def goal(self) -> Goal:
        """The scenario's goal ball (no heading)."""
        return Goal(self.scenario.goal_position, self.scenario.goal_radius)


def _start_state(scenario: Scenario) -> np.ndarray:
    """The start: its position and attitude, surging at the start speed through the water
    (the velocity over ground adds the current there, in the body frame)."""
    x = np.zeros(NX)
    x[0:3] = scenario.start_position
    x[THETA], x[PSI] = scenario.start_pitch, scenario.start_yaw
    x[VELOCITY] = -relative_velocity(x[None, :], scenario.current)[0]
    x[U] += scenario.start_speed
    return x


def start_motion_problem(scenario: Scenario, vehicle: VehicleParameters) -> Rejection | None:
    """A start pitch beyond the vehicle's limit or a start speed beyond its top speed."""
    if abs(scenario.start_pitch) > vehicle.pitch_cmd_max:
        return Rejection(f"|{scenario.start_pitch:g}| rad exceeds the pitch limit"
                         f" {vehicle.pitch_cmd_max:.4f} rad", PlanStatus.INVALID_START,
                         "start.pitch")
    if scenario.start_speed > vehicle.max_speed:
        return Rejection(f"{scenario.start_speed:g} m/s exceeds the vehicle's top speed"
                         f" {vehicle.max_speed:.4f} m/s (steady speed at thrust_max)",
                         PlanStatus.INVALID_START, "start.speed")
    return None


def point_problem(point: np.ndarray, checker: ValidityChecker) -> str | None:
    """Why ``point`` (m) cannot be a start or goal, or None."""
    if not checker.in_bounds(point)[0]:
        return f"{np.round(point, 3).tolist()} is outside bounds"
    inner = np.minimum(point - checker.bounds_min, checker.bounds_max - point)
    short = np.nonzero(inner < BOUNDS_MARGIN)[0]
    if len(short):
        axis = int(short[0])
        return (f"{np.round(point, 3).tolist()} is {inner[axis]:.3g} m from the bounds along"
                f" {'xyz'[axis]} (must be >= {BOUNDS_MARGIN[axis]:g} m inside)")
    if not checker.point_valid(point):
        distance = checker.distance(point)
        nearest = checker.nearest_obstacle(point)
        if distance <= 0.0:
            return f"inside obstacle {nearest!r}"
        return (f"within clearance {checker.clearance:g} m of obstacle"
                f" {nearest!r} (distance {distance:.3f} m)")
    return None


def current_problem(scenario: Scenario, vehicle: VehicleParameters,
                     objective: Objective) -> str | None:
    """Why the current keeps the vehicle from the goal, or None: the conservative check
    of :mod:`rksp.planner.core.reachability` at the speed through the water the objective
    may use (a cruise plan its cruise speed, the others the top speed or the cap)."""
    speed = vehicle.max_speed
    if objective.kind is ObjectiveKind.CRUISE:
        speed = objective.planning_speed(vehicle)
    elif objective.kind is ObjectiveKind.MIN_TIME and objective.speed is not None:
        speed = objective.speed
    reachable, reason = goal_reachable(scenario.current, scenario.start_position,
                                       scenario.goal_position, scenario.bounds_min,
                                       scenario.bounds_max, speed)
    return None if reachable else reason


def build_problem(raw: Mapping[str, Any] | Scenario,
                  objective: Objective | None = None) -> PlanningProblem | Rejection:
    """Validate a scenario (decoded JSON or parsed) and an objective (default: cruise at
    the vehicle's cruise speed) and build the problem, or say which field is wrong and
    why (status ``INVALID_PROBLEM``, ``INVALID_START`` or ``INVALID_GOAL``)."""
    try:
        scenario = raw if isinstance(raw, Scenario) else parse_scenario(raw)
    except ScenarioError as err:
        return Rejection(err.reason, PlanStatus.INVALID_PROBLEM, err.path)
    try:
        vehicle = VehicleParameters.default().with_overrides(scenario.vehicle)
    except ParameterError as err:
        return Rejection(err.reason, PlanStatus.INVALID_PROBLEM, f"vehicle.{err.field}")
    objective = objective or Objective()
    distance = float(np.linalg.norm(scenario.goal_position - scenario.start_position))
    rejection = (start_motion_problem(scenario, vehicle)
                 or objective_problem(objective, vehicle, distance))
    if rejection:
        return rejection
    vehicle = dataclasses.replace(vehicle, cruise_speed=objective.planning_speed(vehicle))
    checker = ValidityChecker(scenario.obstacles, scenario.clearance, scenario.bounds_min,
                              scenario.bounds_max)
    reason = point_problem(scenario.start_position, checker)
    if reason:
        return Rejection(reason, PlanStatus.INVALID_START, "start.position")
    reason = point_problem(scenario.goal_position, checker)
    if reason:
        return Rejection(reason, PlanStatus.INVALID_GOAL, "goal.position")
    reason = current_problem(scenario, vehicle, objective)
    if reason:
        return Rejection(reason, PlanStatus.INVALID_GOAL, "current")
    return PlanningProblem(scenario, vehicle, _start_state(scenario), checker, objective)
