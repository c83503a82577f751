"""Closed-loop mission simulation: plan, fly, sense, re-plan (scenarios 2 and 3 of the seed).

The vehicle flies its current plan with the plan's controls as feed-forward
plus the LQR feedback of :mod:`rksp.dynamics.tracking`, at the plan's own step,
through the actuators' amplitude and slew limits.
Every ``SENSE_PERIOD`` seconds the sonar (:mod:`rksp.mission.sonar`) reveals
unknown static obstacles and moving obstacles (which really move); a new
detection, ``MOVING_UPDATE_PERIOD`` seconds with a moving obstacle in view, a
plan that no longer reaches the goal (a fallback) or a conflict the last
re-plan left, triggers a re-plan through a
:class:`~rksp.mission.interface.PlannerInterface`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from rksp.dynamics.actuators import trimmed
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.tracking import FineStepper, lqr_gain, tracked_control
from rksp.mission.interface import PlannerInterface
from rksp.mission.sonar import sensed
from rksp.planner.core.flyability import FlyabilityReport, check_flyable
from rksp.planner.core.outcome import Rejection, ReplanStatus
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.trajectory import Trajectory, json_value
from rksp.planner.core.validity import MovingObstacle
from rksp.planner.lrk.update import ObstacleUpdate, ReplanMethod, ReplanResult, SectionRefinement

SENSE_PERIOD = 1.0           # s between sonar pings
MOVING_UPDATE_PERIOD = 10.0  # s between re-plans while a moving obstacle is in view


class MissionStatus(StrEnum):
    """How a simulated mission ended: in the goal ball, on a plan that ended short of
    it, or without an initial plan."""

    REACHED = "REACHED"
    STALLED = "STALLED"
    PLAN_FAILED = "PLAN_FAILED"


@dataclass(frozen=True)
class ReplanRecord:
    """One re-plan of the mission: when (s), why, what came back, how long the call took
    as the mission loop saw it (ms), and whether the plan it returned passed the
    flyability check (None when the plan was unchanged)."""

    t: float
    trigger: str
    status: ReplanStatus
    method: ReplanMethod | None
    latency_ms: float
    plan_ms: float | None
    refinement: SectionRefinement | None
    flyable: bool | None


@dataclass(frozen=True)
class MissionStats:
    """A mission's figures (the seed's Table 2 columns among them): why it failed (if it
    did), local paths re-planned, the initial plan's tree size and length (m), the
    executed path's length (m) and duration (s), and the flyability check of the
    executed flight against the true world (every static obstacle, hidden ones too, and
    the moving ones where they really were)."""

    reason: str | None
    replanned_local_paths: int
    offspring_vertices: int | None
    initial_path_length_m: float | None
    path_cost_m: float
    duration_s: float
    flyability: FlyabilityReport | None = None


@dataclass(frozen=True)
class MissionResult:
    """The executed flight (times (N,) s, states (N, 12), applied controls (N-1, 3)), the
    re-plan log and the figures; for plots, the initial plan's positions and each
    re-planned section's."""

    status: MissionStatus
    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    replans: tuple[ReplanRecord, ...]
    stats: MissionStats
    initial: np.ndarray | None = field(default=None, metadata={"json": False})
    sections: tuple[np.ndarray, ...] = field(default=(), metadata={"json": False})

    def to_json(self) -> dict[str, Any]:
        """``{"status", "executed", "replans", "stats"}``; ``executed`` in the shared
        sample format (the last control repeated)."""
        executed: list[dict[str, Any]] = []
        if len(self.t):
            controls = (np.vstack([self.controls, self.controls[-1:]]) if len(self.controls)
                        else np.zeros((len(self.t), 3)))
            executed = Trajectory(self.t, self.states, controls).to_samples()
        return {"status": self.status.value, "executed": executed,
                "replans": json_value(self.replans), "stats": json_value(self.stats)}


class _Sonar:
    """What the vehicle has seen so far, and when it last reported moving obstacles."""

    def __init__(self, problem: PlanningProblem) -> None:
        sc = problem.scenario
        self.scenario = sc
        self.unknown = {ob.id: ob for ob in sc.unknown_obstacles}
        self.moving = {ob.id: ob for ob in sc.moving_obstacles}
        self.revealed: dict[str, Obstacle] = {}
        self.seen_moving: dict[str, None] = {}     # insertion-ordered set
        self.last_moving_update = -math.inf

    def ping(self, t: float, x: np.ndarray) -> tuple[str | None, bool]:
        """A ping at time ``t`` from state ``x``: what it found worth a re-plan (or None),
        and whether a moving obstacle is in view."""
        sc, trigger = self.scenario, None
        for ident, ob in self.unknown.items():
            if ident not in self.revealed and sensed(ob, x[:3], x[5], sc.sensor_range,
                                                     sc.sensor_fov):
                self.revealed[ident] = ob
                trigger = f"unknown obstacle {ident} detected"
        in_view = [i for i, ob in self.moving.items()
                   if sensed(ob.moved(t), x[:3], x[5], sc.sensor_range, sc.sensor_fov)]
        new_moving = [i for i in in_view if i not in self.seen_moving]
        if new_moving:
            trigger = trigger or f"moving obstacle {new_moving[0]} detected"
        elif in_view and t - self.last_moving_update >= MOVING_UPDATE_PERIOD:
            trigger = trigger or f"moving obstacle {in_view[0]} update"
        self.seen_moving.update(dict.fromkeys(in_view))
        return trigger, bool(in_view)

    def update(self, t: float) -> ObstacleUpdate:
        """The obstacle update of a re-plan at ``t``: every revealed static obstacle and
        every moving one seen so far, where it is now."""
        reports = tuple(MovingObstacle(self.moving[i].moved(t), t) for i in self.seen_moving)
        return ObstacleUpdate(static=tuple(self.revealed.values()), moving=reports)


class _Plant:
    """The simulated vehicle: it flies a plan's control as feed-forward plus LQR feedback
    on the deviation from the plan's state, through the actuator limits (amplitude, and
    fin and thrust slew from the control it applied before, trimmed at the start)."""

    def __init__(self, vehicle: VehicleParameters, x0: np.ndarray) -> None:
        self.vehicle = vehicle
        self.stepper = FineStepper(vehicle)
        self.previous = trimmed(vehicle, x0)
        self.last_step = np.inf

    def fly(self, x: np.ndarray, feed_forward: np.ndarray, reference: np.ndarray,
            step: float) -> tuple[np.ndarray, np.ndarray]:
        """One step of ``step`` s from ``x``: the next state and the control applied."""
        gain = lqr_gain(self.vehicle, round(step, 6))
        # a change between two held controls, over the shorter of the steps either side
        u = tracked_control(self.vehicle, gain, x, reference, feed_forward, self.previous,
                            min(step, self.last_step))
        self.previous, self.last_step = u, step
        return self.stepper(x, u, step), u


def _replan(planner: PlannerInterface, trajectory: Trajectory, version: int, t: float,
            trigger: str, update: ObstacleUpdate) -> tuple[ReplanResult, ReplanRecord]:
    started = time.perf_counter()
    result = planner.replan(trajectory, version, t, update)
    latency = round(1e3 * (time.perf_counter() - started), 1)
    report = result.stats.flyability
    return result, ReplanRecord(round(t, 2), trigger, result.status, result.method, latency,
                                result.stats.plan_ms, result.stats.refinement,
                                None if report is None else report.passed)


def _section(trajectory: Trajectory, span: tuple[float, float] | None) -> np.ndarray:
    """Positions of a new plan over its re-planned section's time span (the fallback's
    or resumed plan's whole rest when no span is reported)."""
    if span is None:
        return trajectory.states[:, :3].copy()
    first, last = np.searchsorted(trajectory.t, span)
    return trajectory.states[first:last + 1, :3].copy()


def executed_flyability(problem: PlanningProblem, t: np.ndarray, states: np.ndarray,
                        applied: np.ndarray) -> FlyabilityReport | None:
    """The flyability check of an executed flight (``applied`` (N-1, 3) controls, the
    last one held at the end) against every obstacle of the scenario where it really
    is: known and hidden static ones, moving ones on their true tracks."""
    if len(t) < 2:
        return None
    sc = problem.scenario
    flight = Trajectory(t, states, np.vstack([applied, applied[-1:]]))
    truth = [MovingObstacle(ob, 0.0) for ob in sc.moving_obstacles]
    return check_flyable(flight, problem, static=[*sc.obstacles, *sc.unknown_obstacles],
                         moving=truth, growth=0.0)


def _failed(reason: Rejection) -> MissionResult:
    stats = MissionStats(reason.message, 0, None, None, 0.0, 0.0)
    return MissionResult(MissionStatus.PLAN_FAILED, np.zeros(0), np.zeros((0, 12)),
                         np.zeros((0, 3)), (), stats)


def fly_mission(problem: PlanningProblem, planner: PlannerInterface, seed: int = 0,
                max_time: float = 3600.0) -> MissionResult:
    """Plan with the known obstacles, then fly, sense and re-plan until the goal (or
    until the plan ends short of it, or ``max_time`` s)."""
    initial = planner.plan(seed)
    if isinstance(initial, Rejection):
        return _failed(initial)
    trajectory, version = initial.trajectory, initial.version
    goal, sonar = problem.goal, _Sonar(problem)
    x, t, next_ping = trajectory.states[0].copy(), 0.0, 0.0
    plant = _Plant(problem.vehicle, x)
    executed, times, applied = [x.copy()], [0.0], []
    replans: list[ReplanRecord] = []
    sections: list[np.ndarray] = []
    conflict_left, stalled = False, None
    while t < max_time and not goal.contains(x):
        if t >= next_ping:
            next_ping += SENSE_PERIOD
            trigger, in_view = sonar.ping(t, x)
            if not goal.contains(trajectory.states[-1]):
                trigger = trigger or "the plan does not reach the goal (fallback)"
            if conflict_left:
                trigger = trigger or "a known conflict remains on the plan"
            if trigger is not None:
                if in_view:
                    sonar.last_moving_update = t
                result, record = _replan(planner, trajectory, version, t, trigger,
                                         sonar.update(t))
                replans.append(record)
                if result.status is not ReplanStatus.STILL_VALID:
                    trajectory, version = result.trajectory, result.version
                    sections.append(_section(trajectory, result.stats.section_t))
                conflict_left = result.stats.remaining_conflict is not None
        k = int(np.searchsorted(trajectory.t, t + 1e-9, side="right")) - 1
        if k >= len(trajectory.t) - 1:
            stalled = "the plan ended outside the goal ball"
            break
        step = float(trajectory.t[k + 1] - trajectory.t[k])
        x, u = plant.fly(x, trajectory.controls[k], trajectory.states[k], step)
        t += step
        executed.append(x.copy())
        applied.append(u)
        times.append(t)
    states = np.asarray(executed)
    reached = stalled is None and goal.contains(states[-1])
    if not reached and stalled is None:
        stalled = f"not in the goal ball after {max_time:g} s"
    status = MissionStatus.REACHED if reached else MissionStatus.STALLED
    length = float(np.linalg.norm(np.diff(states[:, :3], axis=0), axis=1).sum())
    controls = np.asarray(applied).reshape(-1, 3)
    stats = MissionStats(stalled, sum(r.status is ReplanStatus.REPLANNED for r in replans),
                         initial.offspring_vertices, initial.path_length_m, round(length, 3),
                         round(times[-1], 3), executed_flyability(problem, np.asarray(times),
                                                                  states, controls))
    return MissionResult(status, np.asarray(times), states, controls,
                         tuple(replans), stats, initial.trajectory.states[:, :3].copy(),
                         tuple(sections))
