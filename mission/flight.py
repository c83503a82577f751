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

:class:`~rksp.mission.world.Disturbances` make it harder: noisy moving-obstacle
reports, an obstacle that turns after its first sighting (the world of
:mod:`rksp.mission.world`), and a plant with more (or less) drag than the
planner's model, flown by the planner's model's controller.  The executed
flight is checked against the truth: the true tracks and the plant's model.
A vehicle that lags a plan which reaches the goal flies on past the plan's end,
for at most ``RUN_OUT_S`` seconds, on its last control and its last state moved
on at its last velocity (a plan ends on entering the goal ball, so a plant a
few cm behind it would otherwise stop just outside).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from rksp.dynamics.actuators import trimmed
from rksp.dynamics.current import CurrentField, relative_velocity
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.tracking import FineStepper, lqr_gain, tracked_control
from rksp.mission.interface import PlannerInterface
from rksp.mission.world import (
    MOVING_UPDATE_PERIOD,
    Disturbances,
    World,
    executed_flyability,
    plant_vehicle,
)
from rksp.planner.core.flyability import FlyabilityReport
from rksp.planner.core.outcome import Rejection, ReplanStatus
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.trajectory import Trajectory, json_value
from rksp.planner.lrk.update import ObstacleUpdate, ReplanMethod, ReplanResult, SectionRefinement

__all__ = ["MOVING_UPDATE_PERIOD", "SENSE_PERIOD", "Disturbances", "MissionResult",
           "MissionStats", "MissionStatus", "ReplanRecord", "executed_flyability",
           "fly_mission"]

SENSE_PERIOD = 1.0           # s between sonar pings
RUN_OUT_S = 5.0              # s a vehicle lagging a plan to the goal flies on past its end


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
    executed path's length (m) and duration (s), the flyability check of the
    executed flight against the true world (every static obstacle, hidden ones too, the
    moving ones where they really were, the plant's model), and how long (s) the
    vehicle flew on past the end of a plan that reached the goal (a lagging plant)."""

    reason: str | None
    replanned_local_paths: int
    offspring_vertices: int | None
    initial_path_length_m: float | None
    path_cost_m: float
    duration_s: float
    flyability: FlyabilityReport | None = None
    run_out_s: float = 0.0


@dataclass(frozen=True)
class MissionResult:
    """The executed flight (times (N,) s, states (N, 12), applied controls (N-1, 3)), the
    re-plan log and the figures; for plots, the initial plan's positions and each
    re-planned section's; when the sonar first saw each moving obstacle (s, by id); the
    body-frame velocity through the water (N, 3) m/s where a current flows (None in
    still water)."""

    status: MissionStatus
    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    replans: tuple[ReplanRecord, ...]
    stats: MissionStats
    initial: np.ndarray | None = field(default=None, metadata={"json": False})
    sections: tuple[np.ndarray, ...] = field(default=(), metadata={"json": False})
    first_seen: dict[str, float] = field(default_factory=dict)
    velocity_water: np.ndarray | None = field(default=None, metadata={"json": False})

    def to_json(self) -> dict[str, Any]:
        """``{"status", "executed", "replans", "stats"}``; ``executed`` in the shared
        sample format (the last control repeated)."""
        executed: list[dict[str, Any]] = []
        if len(self.t):
            controls = (np.vstack([self.controls, self.controls[-1:]]) if len(self.controls)
                        else np.zeros((len(self.t), 3)))
            executed = Trajectory(self.t, self.states, controls,
                                  self.velocity_water).to_samples()
        return {"status": self.status.value, "executed": executed,
                "replans": json_value(self.replans), "stats": json_value(self.stats)}


class _Plant:
    """The simulated vehicle: it flies a plan's control as feed-forward plus LQR feedback
    on the deviation from the plan's state, through the actuator limits (amplitude, and
    fin and thrust slew from the control it applied before, trimmed at the start).

    The controller (gain and actuator limits) is ``controller``'s, the planner's model;
    the motion is ``plant``'s (the same vehicle, or one with other drag), in the
    scenario's current (the planner flies the same one).
    """

    def __init__(self, controller: VehicleParameters, plant: VehicleParameters,
                 x0: np.ndarray, current: CurrentField) -> None:
        self.controller = controller
        self.stepper = FineStepper(plant, current)
        self.previous = trimmed(plant, x0, current)
        self.last_step = np.inf

    def fly(self, x: np.ndarray, feed_forward: np.ndarray, reference: np.ndarray,
            step: float) -> tuple[np.ndarray, np.ndarray]:
        """One step of ``step`` s from ``x``: the next state and the control applied."""
        gain = lqr_gain(self.controller, round(step, 6))
        # a change between two held controls, over the shorter of the steps either side
        u = tracked_control(self.controller, gain, x, reference, feed_forward, self.previous,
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


def _run_out(trajectory: Trajectory, t: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Past the end of a plan (at ``t`` s): the feed-forward (its last control), the
    reference (its last state moved on at its last step's velocity) and the step (its
    last one, s) a lagging vehicle flies on."""
    step = float(trajectory.t[-1] - trajectory.t[-2])
    reference = trajectory.states[-1].copy()
    velocity = (trajectory.states[-1, :3] - trajectory.states[-2, :3]) / step
    reference[:3] += velocity * (t - float(trajectory.t[-1]))
    return trajectory.controls[-1], reference, step


def _given_up(since: float, t: float, result: ReplanResult) -> str:
    """Why a mission stopped after fallbacks only from ``since`` to ``t`` (s)."""
    reasons = dict.fromkeys(a.reason for a in result.tried if not a.succeeded)
    return (f"only fallbacks from t={since:.1f} s to t={t:.1f} s; the last re-plan's"
            f" methods: {'; '.join(list(reasons)[:2]) or 'none tried'}")


def _failed(reason: Rejection) -> MissionResult:
    stats = MissionStats(reason.message, 0, None, None, 0.0, 0.0)
    return MissionResult(MissionStatus.PLAN_FAILED, np.zeros(0), np.zeros((0, 12)),
                         np.zeros((0, 3)), (), stats)


def fly_mission(problem: PlanningProblem, planner: PlannerInterface, seed: int = 0,
                max_time: float = 3600.0, disturbances: Disturbances | None = None,
                fallback_limit_s: float = math.inf) -> MissionResult:
    """Plan with the known obstacles, then fly, sense and re-plan until the goal (or
    until the plan ends short of it, or ``max_time`` s, or ``fallback_limit_s`` s of
    nothing but fallbacks).

    Parameters
    ----------
    problem : the mission; its scenario's hidden and moving obstacles are the truth
        the sonar reveals.
    planner : plans (with ``seed``) and re-plans.
    seed : the initial plan's seed.
    max_time : s of mission time before the mission stops short.
    disturbances : noisy reports, a velocity change, a plant with other drag; default
        none.
    fallback_limit_s : s of mission time after which a mission whose every re-plan has
        returned a fallback (``NO_SAFE_REPLAN``) stops short, saying why; default never.

    Raises
    ------
    ValueError
        ``disturbances`` that do not fit the problem (a velocity change of an obstacle
        the scenario has not, a drag factor that leaves no valid vehicle).
    """
    disturbances = disturbances or Disturbances()
    world = World(problem, disturbances)
    vehicle = plant_vehicle(problem.vehicle, disturbances.plant_drag_factor)
    initial = planner.plan(seed)
    if isinstance(initial, Rejection):
        return _failed(initial)
    trajectory, version = initial.trajectory, initial.version
    goal = problem.goal
    x, t, next_ping = trajectory.states[0].copy(), 0.0, 0.0
    plant = _Plant(problem.vehicle, vehicle, x, problem.current)
    executed, times, applied = [x.copy()], [0.0], []
    replans: list[ReplanRecord] = []
    sections: list[np.ndarray] = []
    conflict_left, stalled, fallback_since = False, None, None
    while t < max_time and not goal.contains(x):
        if t >= next_ping:
            next_ping += SENSE_PERIOD
            trigger, in_view = world.ping(t, x)
            if not goal.contains(trajectory.states[-1]):
                trigger = trigger or "the plan does not reach the goal (fallback)"
            if conflict_left:
                trigger = trigger or "a known conflict remains on the plan"
            if trigger is not None:
                if in_view:
                    world.last_moving_update = t
                result, record = _replan(planner, trajectory, version, t, trigger,
                                         world.update(t))
                replans.append(record)
                if result.status is not ReplanStatus.STILL_VALID:
                    trajectory, version = result.trajectory, result.version
                    sections.append(_section(trajectory, result.stats.section_t))
                conflict_left = result.stats.remaining_conflict is not None
                if result.status is not ReplanStatus.NO_SAFE_REPLAN:
                    fallback_since = None
                elif fallback_since is None:
                    fallback_since = t
                if fallback_since is not None and t - fallback_since >= fallback_limit_s:
                    stalled = _given_up(fallback_since, t, result)
                    break
        k = int(np.searchsorted(trajectory.t, t + 1e-9, side="right")) - 1
        if k < len(trajectory.t) - 1:
            step = float(trajectory.t[k + 1] - trajectory.t[k])
            feed_forward, reference = trajectory.controls[k], trajectory.states[k]
        elif not goal.contains(trajectory.states[-1]):
            stalled = "the plan ended outside the goal ball"
            break
        elif t - float(trajectory.t[-1]) >= RUN_OUT_S - 1e-9:
            stalled = f"not in the goal ball {RUN_OUT_S:g} s after the plan's end"
            break
        else:
            # the plan reaches the goal, the vehicle lags it (a plant with more drag)
            feed_forward, reference, step = _run_out(trajectory, t)
        x, u = plant.fly(x, feed_forward, reference, step)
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
    report = executed_flyability(problem, np.asarray(times), states, controls,
                                 tracks=tuple(world.tracks.values()), vehicle=vehicle)
    stats = MissionStats(stalled, sum(r.status is ReplanStatus.REPLANNED for r in replans),
                         initial.offspring_vertices, initial.path_length_m, round(length, 3),
                         round(times[-1], 3), report,
                         round(max(0.0, times[-1] - float(trajectory.t[-1])), 3))
    return MissionResult(status, np.asarray(times), states, controls,
                         tuple(replans), stats, initial.trajectory.states[:, :3].copy(),
                         tuple(sections), dict(world.first_seen),
                         None if problem.current.is_still
                         else relative_velocity(states, problem.current))
