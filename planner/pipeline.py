"""The planning pipeline: RKP, then NPO pruning and refinement, as one call.

The request's time budget covers the whole call: RKP may use all of it; the
refinement gets what is left (IPOPT's wall-time limit), so a budget spent
by RKP gives a reported fallback, never a silent one.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np
from rksp.dynamics.simulator import NX, ClosedLoopSimulator
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.trajectory import PlanResult, Trajectory, Waypoints
from rksp.planner.npo.refine import path_figures, prune, refine
from rksp.planner.rkp.planner import RKPlanner, RKPSettings


def _as_trajectory(states: np.ndarray, controls: np.ndarray, dt: float) -> Trajectory:
    return Trajectory(dt * np.arange(len(states)), states, np.vstack([controls, controls[-1:]]))


def plan(problem: PlanningProblem, settings: RKPSettings, refine_path: bool = True,
         sim: ClosedLoopSimulator | None = None,
         refine_budget: float | None = None) -> PlanResult:
    """Plan with RKP and, unless ``refine_path`` is False, refine with NPO.

    IPOPT's wall-time limit is what remains of ``settings.time_budget``, capped at
    ``refine_budget`` (s) when given."""
    started = time.perf_counter()
    sim = sim or ClosedLoopSimulator(problem.vehicle)
    rkp = RKPlanner(problem, settings, sim).solve()
    if not rkp.status.is_success or rkp.trajectory is None or rkp.waypoints is None:
        return rkp
    stats: dict[str, Any] = dict(rkp.stats)
    stats["rkp"] = path_figures(rkp.trajectory.states, rkp.trajectory.duration,
                            len(rkp.waypoints.positions))
    timings: dict[str, float] = {"rkp_s": rkp.stats["planning_time_s"]}
    if not refine_path:
        stats.update(timings=timings, refinement={"accepted": False,
                                                  "reason": "skipped (--no-refine)"})
        return replace(rkp, stats=stats)
    pruned_path, prune_stats = prune(problem, rkp.trajectory, rkp.waypoints)
    timings["prune_s"] = prune_stats.pop("time_s")
    stats["pruning"] = prune_stats
    dt = sim.dt
    flight = pruned_path.flight
    warm = _as_trajectory(flight.states, flight.controls, dt)
    times = np.concatenate([[0.0], dt * np.asarray(flight.capture_index[:-1])])
    waypoints = Waypoints(pruned_path.waypoints, pruned_path.headings, times)
    stats["pruned"] = path_figures(warm.states, warm.duration, len(waypoints.positions))
    u_start = sim.initial_state(problem.start_state)[NX:NX + 3]
    remaining = settings.time_budget - (time.perf_counter() - started)
    if refine_budget is not None:
        remaining = min(remaining, refine_budget)
    refined, refinement = refine(problem, warm, u_start, remaining)
    timings["build_s"] = refinement.pop("build_time_s")
    timings["solve_s"] = refinement.pop("solve_time_s")
    refinement["wall_time_limit_s"] = round(max(remaining, 0.1), 3)
    stats["refinement"] = refinement
    trajectory = warm
    if refined is not None:
        trajectory = refined
        stats["refined"] = path_figures(refined.states, refined.duration, None)
    timings["total_s"] = round(time.perf_counter() - started, 3)
    stats["timings"] = timings
    stats["path_length_m"] = round(trajectory.length, 3)
    stats["duration_s"] = round(trajectory.duration, 3)
    stats["waypoints"] = len(waypoints.positions)
    return replace(rkp, trajectory=trajectory, waypoints=waypoints, stats=stats)
