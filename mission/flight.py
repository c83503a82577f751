"""Closed-loop mission simulation: plan, fly, sense, re-plan (scenarios 2 and 3 of the seed).

The vehicle flies its current plan with the plan's controls as feed-forward
plus the LQR feedback of :mod:`rksp.dynamics.tracking`, at the plan's own step.
Every ``SENSE_PERIOD`` seconds a forward-looking sonar (the scenario's
``sensor`` range and full cone angle about the heading) reveals unknown
static obstacles and moving obstacles (which really move); a new detection,
or ``MOVING_UPDATE_PERIOD`` seconds with a moving obstacle in view, triggers
a re-plan through a :class:`PlannerInterface`, so the same loop can run
in-process or, later, through the REST API.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from rksp.dynamics.tracking import FineStepper, lqr_gain, path_frame_error
from rksp.planner.core.moving import MovingObstacle
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.lrk.replanner import ObstacleUpdate, Replanner, ReplanResult, ReplanStatus
from rksp.planner.pipeline import plan
from rksp.planner.rkp.planner import RKPSettings

SENSE_PERIOD = 1.0           # s between sonar pings
MOVING_UPDATE_PERIOD = 10.0  # s between re-plans while a moving obstacle is in view


class PlannerInterface(Protocol):
    """What the mission loop needs from a planner (in-process or over HTTP)."""

    def plan(self, seed: int) -> tuple[Trajectory, int] | str:
        """An initial plan and its version, or why there is none."""

    def replan(self, trajectory: Trajectory, version: int, t_now: float,
               update: ObstacleUpdate) -> ReplanResult:
        """A repaired plan for an obstacle update."""


class InProcessPlanner:
    """:class:`PlannerInterface` over the library (RKP + NPO, then LRK)."""

    def __init__(self, problem: PlanningProblem, replan_budget: float = 2.0,
                 refine: bool = True) -> None:
        self.problem = problem
        self.refine = refine
        self.replanner = Replanner(problem, replan_budget)
        self.stats: dict[str, Any] = {}

    def plan(self, seed: int) -> tuple[Trajectory, int] | str:
        result = plan(self.problem, RKPSettings(seed=seed), refine_path=self.refine)
        self.stats = result.stats
        if result.trajectory is None or not result.status.is_success:
            return f"{result.status.value}: {result.message}"
        return result.trajectory, 1

    def replan(self, trajectory: Trajectory, version: int, t_now: float,
               update: ObstacleUpdate) -> ReplanResult:
        return self.replanner.replan(trajectory, version, t_now, update)


def sensed(ob: Obstacle, position: np.ndarray, heading: float, sensor_range: float,
           fov: float) -> bool:
    """Whether the sonar at ``position`` looking along ``heading`` sees ``ob``."""
    extent = ob.radius if ob.type != "box" else 0.5 * float(np.linalg.norm(ob.size[:2]))
    delta = ob.center - position
    if np.linalg.norm(delta) - extent > sensor_range:
        return False
    bearing = math.atan2(delta[1], delta[0])
    off = abs(math.atan2(math.sin(bearing - heading), math.cos(bearing - heading)))
    spread = math.atan2(extent, max(float(np.linalg.norm(delta[:2])), 1e-6))
    return off - spread <= fov / 2.0


@dataclass
class MissionResult:
    """``status`` REACHED / STALLED / PLAN_FAILED; executed samples and the re-plan log.
    (Collisions are not judged here: the tests and the benchmark check the executed
    path independently.)"""

    status: str
    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    replans: list[dict[str, Any]] = field(default_factory=list)
    stats: dict[str, Any] = field(default_factory=dict)
    initial: np.ndarray | None = None                 # positions (N, 3) of the first plan
    sections: list[np.ndarray] = field(default_factory=list)  # re-planned sections' positions


def fly_mission(problem: PlanningProblem, planner: PlannerInterface, seed: int = 0,
                max_time: float = 3600.0) -> MissionResult:
    """Plan with the known obstacles, then fly, sense and re-plan until the goal."""
    sc = problem.scenario
    initial = planner.plan(seed)
    if isinstance(initial, str):
        empty = np.zeros((0, 12))
        return MissionResult("PLAN_FAILED", np.zeros(0), empty, np.zeros((0, 3)),
                             stats={"reason": initial})
    trajectory, version = initial
    unknown = {ob.id: ob for ob in sc.unknown_obstacles}
    moving = {ob.id: ob for ob in sc.moving_obstacles}
    revealed: dict[str, Obstacle] = {}
    seen_moving: set[str] = set()
    stepper = FineStepper(problem.vehicle)
    x = trajectory.states[0].copy()
    t, k = 0.0, 0
    executed, times = [x.copy()], [0.0]
    applied: list[np.ndarray] = []
    replans: list[dict[str, Any]] = []
    next_ping, last_moving_update = 0.0, -math.inf
    conflict_left = False
    initial_positions = trajectory.states[:, :3].copy()
    sections: list[np.ndarray] = []
    lo = np.array([-problem.vehicle.fin_max, -problem.vehicle.fin_max,
                   problem.vehicle.thrust_min])
    hi = np.array([problem.vehicle.fin_max, problem.vehicle.fin_max,
                   problem.vehicle.thrust_max])
    while t < max_time:
        if np.linalg.norm(x[:3] - sc.goal_position) <= sc.goal_radius:
            break
        if t >= next_ping:
            next_ping += SENSE_PERIOD
            trigger = None
            for ident, ob in unknown.items():
                if ident not in revealed and sensed(ob, x[:3], x[5], sc.sensor_range,
                                                    sc.sensor_fov):
                    revealed[ident] = ob
                    trigger = f"unknown obstacle {ident} detected"
            in_view = [i for i, ob in moving.items()
                       if sensed(ob.moved(t), x[:3], x[5], sc.sensor_range, sc.sensor_fov)]
            new_moving = [i for i in in_view if i not in seen_moving]
            if new_moving:
                trigger = trigger or f"moving obstacle {new_moving[0]} detected"
            elif in_view and t - last_moving_update >= MOVING_UPDATE_PERIOD:
                trigger = trigger or f"moving obstacle {in_view[0]} update"
            seen_moving.update(in_view)
            if np.linalg.norm(trajectory.states[-1, :3] - sc.goal_position) > sc.goal_radius:
                trigger = trigger or "the plan does not reach the goal (fallback)"
            if conflict_left:
                trigger = trigger or "a known conflict remains on the plan"
            if trigger is not None:
                if in_view:
                    last_moving_update = t
                reports = tuple(MovingObstacle(moving[i].moved(t), t) for i in seen_moving)
                update = ObstacleUpdate(static=tuple(revealed.values()), moving=reports)
                started = time.perf_counter()
                result = planner.replan(trajectory, version, t, update)
                replans.append(_record(t, trigger, result, time.perf_counter() - started))
                if result.status is not ReplanStatus.STILL_VALID:
                    trajectory, version = result.trajectory, result.version
                    sections.append(_section(trajectory, result.stats.get("section_t")))
                conflict_left = "remaining_conflict" in result.stats
        k = int(np.searchsorted(trajectory.t, t + 1e-9, side="right")) - 1
        if k >= len(trajectory.t) - 1:
            return MissionResult("STALLED", np.asarray(times), np.asarray(executed),
                                 np.asarray(applied), replans,
                                 {"reason": "the plan ended outside the goal ball"},
                                 initial_positions, sections)
        step = float(trajectory.t[k + 1] - trajectory.t[k])
        gain = lqr_gain(problem.vehicle, round(step, 6))
        u = np.clip(trajectory.controls[k] - gain @ path_frame_error(x, trajectory.states[k]),
                    lo, hi)
        x = stepper(x, u, step)
        t += step
        executed.append(x.copy())
        applied.append(u)
        times.append(t)
    states = np.asarray(executed)
    status = ("REACHED" if np.linalg.norm(states[-1, :3] - sc.goal_position) <= sc.goal_radius
              else "STALLED")
    return MissionResult(status, np.asarray(times), states, np.asarray(applied), replans,
                         {"replanned_local_paths": sum(r["status"] == "REPLANNED"
                                                       for r in replans)},
                         initial_positions, sections)


def _section(trajectory: Trajectory, span: list[float] | None) -> np.ndarray:
    """Positions of a new plan over its re-planned section's time span (the fallback's
    or resumed plan's whole rest when no span is reported)."""
    if span is None:
        return trajectory.states[:, :3].copy()
    first, last = np.searchsorted(trajectory.t, span)
    return trajectory.states[first:last + 1, :3].copy()


def _record(t: float, trigger: str, result: ReplanResult, latency: float) -> dict[str, Any]:
    """One entry of the re-plan log (latency in ms as seen by the mission loop)."""
    entry: dict[str, Any] = {"t": round(t, 2), "trigger": trigger, "method": result.method,
                             "status": result.status.value, "latency_ms": round(1e3 * latency, 1)}
    if "plan_ms" in result.stats:
        entry["plan_ms"] = result.stats["plan_ms"]
    if "refinement" in result.stats:
        entry["refinement"] = result.stats["refinement"]
    return entry


def mission_json(mission: MissionResult, plan_stats: dict[str, Any]) -> dict[str, Any]:
    """``{"status", "executed", "replans", "stats"}`` of a mission (shared sample format)."""
    controls = (np.vstack([mission.controls, mission.controls[-1:]]) if len(mission.controls)
                else np.zeros((len(mission.t), 3)))
    executed = Trajectory(mission.t, mission.states, controls).to_samples() if len(
        mission.t) else []
    length = float(np.linalg.norm(np.diff(mission.states[:, :3], axis=0), axis=1).sum()) \
        if len(mission.t) > 1 else 0.0
    stats = dict(mission.stats)
    stats.update(
        offspring_vertices=plan_stats.get("offspring_vertices"),
        replanned_local_paths=sum(r["status"] == "REPLANNED" for r in mission.replans),
        initial_path_length_m=plan_stats.get("path_length_m"),
        path_cost_m=round(length, 3),
        duration_s=round(float(mission.t[-1]), 3) if len(mission.t) else 0.0,
    )
    return {"status": mission.status, "executed": executed, "replans": mission.replans,
            "stats": stats}
