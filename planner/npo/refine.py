"""NPO: prune the RKP path (stages 1 and 2), then refine it by multiple shooting.

The refined plan is accepted only if its certificate passes
(:mod:`rksp.dynamics.tracking`): flown at a fine step it stays within
``TRACKING_TOLERANCE`` of the optimised states, keeps clearance and bounds,
pitch, fin and rate limits, and ends in the goal ball.  Otherwise - or when
IPOPT fails or runs out of time - the result is the pruned path, with
``refinement = {"accepted": false, "reason": ..., "ipopt_status": ...}``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from rksp.dynamics.maneuvers import euler_rates
from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.dynamics.tracking import TrackedFlight, track
from rksp.planner.core.moving import MovingObstacle
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.trajectory import Trajectory, Waypoints
from rksp.planner.npo.corridor import interval_half_spaces
from rksp.planner.npo.follow import WaypointFollower
from rksp.planner.npo.ocp import OCPShape, ocp_for
from rksp.planner.npo.prune import PrunedPath, Pruner

TRACKING_TOLERANCE = 2.0     # m, flown vs optimised position
RATE_TOLERANCE = 1.05        # x the 3 deg/s limits
NODE_SPACING = 5.0           # s, target shooting interval
SLOTS = 4                    # half-spaces per shooting interval (a node has 2 x SLOTS)
TRUST = 25.0                 # m per axis a node may move from the warm start
REACH = 60.0                 # m, obstacles nearer than this get a half-space (> TRUST * sqrt 3)
CLEARANCE_MARGIN = 0.5       # m added to the clearance in the NLP
SUBSTEPS = 4                 # RK4 steps per interval (1.25 s: roll mode well inside RK4 stability)


@dataclass(frozen=True)
class Refinement:
    """NPO's outcome: the trajectory to fly and the figures of every stage."""

    trajectory: Trajectory
    stats: dict[str, Any]


def path_figures(states: np.ndarray, duration: float, waypoints: int | None) -> dict[str, Any]:
    length = float(np.linalg.norm(np.diff(states[:, :3], axis=0), axis=1).sum())
    out: dict[str, Any] = {"duration_s": round(duration, 3), "length_m": round(length, 3)}
    if waypoints is not None:
        out["waypoints"] = waypoints
    return out


def prune(problem: PlanningProblem, rkp: Trajectory, waypoints: Waypoints
          ) -> tuple[PrunedPath, dict[str, Any]]:
    """Stages 1 and 2 from the RKP path (flown anew by the follower when it can be,
    else taken as it is)."""
    sim = ClosedLoopSimulator(problem.vehicle, guidance="los")
    follower = WaypointFollower(sim, problem.checker, problem.goal, problem.goal_radius)
    pruner = Pruner(follower, sim.initial_state(problem.start_state))
    started = time.perf_counter()
    path = pruner.baseline(waypoints.positions, waypoints.headings)
    start_from = "waypoints flown by the follower"
    if path is None or path.steps > len(rkp.t) - 1:
        if waypoints.closed_loop is None:
            raise ValueError("pruning the RKP path needs its vertex states")
        indices = np.round(waypoints.times / sim.dt).astype(int)
        path = Pruner.from_tree_path(waypoints.positions, waypoints.headings,
                                     waypoints.closed_loop, indices, rkp.states,
                                     rkp.controls[:-1])
        start_from = "the RKP trajectory"
    stage1 = pruner.stage1(path)
    stage2 = pruner.stage2(stage1)
    dt = sim.dt
    stats = {
        "time_s": round(time.perf_counter() - started, 3), "started_from": start_from,
        "before": path_figures(path.flight.states, path.steps * dt, len(path.waypoints)),
        "stage1": path_figures(stage1.flight.states, stage1.steps * dt, len(stage1.waypoints)),
        "stage2": path_figures(stage2.flight.states, stage2.steps * dt, len(stage2.waypoints)),
    }
    return stage2, stats


def _warm_start(traj: Trajectory, nodes: int | None = None
                ) -> tuple[np.ndarray, np.ndarray, float, int]:
    T0 = traj.duration
    n = nodes or int(np.clip(round(T0 / NODE_SPACING), 10, 600))
    times = np.linspace(0.0, T0, n + 1)
    index = np.clip(np.searchsorted(traj.t, times), 0, len(traj.t) - 1)
    X0 = traj.states[index]
    U0 = np.array([traj.controls[index[k]:max(index[k + 1], index[k] + 1)].mean(axis=0)
                   for k in range(n)])
    return X0, U0, T0, n


def certify(problem: PlanningProblem, flight: TrackedFlight) -> tuple[str | None, dict]:
    """Reason the tracked flight fails (None if it passes) and its figures."""
    p = problem.vehicle
    deviation = float(np.linalg.norm(flight.states[:, :3] - flight.reference[:, :3], axis=1).max())
    theta_rate, psi_rate = euler_rates(flight.states)
    checker = problem.checker
    positions = flight.states[:, :3]
    clearance = min(checker.distance(x) for x in positions) if checker.obstacles else math.inf
    fin_rate = np.abs(np.diff(flight.controls[:, :2], axis=0)).max() / (flight.t[1] - flight.t[0])
    figures = {"max_tracking_deviation_m": round(deviation, 4),
               "max_dynamics_defect": float(f"{flight.max_defect:.3g}"),
               "min_clearance_m": round(float(clearance), 3),
               "max_pitch_deg": round(math.degrees(np.abs(flight.states[:, 4]).max()), 3),
               "max_pitch_rate_deg_s": round(math.degrees(np.abs(theta_rate).max()), 3),
               "max_yaw_rate_deg_s": round(math.degrees(np.abs(psi_rate).max()), 3),
               "max_fin_rate_deg_s": round(math.degrees(fin_rate), 3)}
    violation = max(0.0, float(np.abs(flight.states[:, 4]).max()) - p.pitch_cmd_max,
                    float(np.abs(theta_rate).max()) - RATE_TOLERANCE * p.pitch_rate_max,
                    float(np.abs(psi_rate).max()) - RATE_TOLERANCE * p.yaw_rate_max)
    figures["max_constraint_violation"] = float(f"{violation:.3g}")
    if deviation > TRACKING_TOLERANCE:
        return f"tracking deviation {deviation:.2f} m exceeds {TRACKING_TOLERANCE} m", figures
    if violation > 0.0:
        return "pitch or rate limit exceeded when flown", figures
    if checker.valid_prefix(positions) < len(positions):
        return "flown path violates clearance or bounds", figures
    if np.linalg.norm(positions[-1] - problem.goal) > problem.goal_radius:
        return "flown path ends outside the goal ball", figures
    return None, figures


def refine(problem: PlanningProblem, warm: Trajectory, u_start: np.ndarray,
           wall_time: float, nodes: int | None = None,
           moving: Sequence[MovingObstacle] = (), t0: float = 0.0
           ) -> tuple[Trajectory | None, dict[str, Any]]:
    """Multiple-shooting refinement of ``warm``; (trajectory, figures) or (None, reason).
    ``nodes``: shooting intervals (default: one per ``NODE_SPACING`` s, 10 to 600);
    ``moving``: obstacles kept clear of at the nodes' times, the start being at ``t0`` s
    (the certificate checks the static obstacles; moving ones are the caller's check)."""
    X0, U0, T0, n = _warm_start(warm, nodes)
    shape = OCPShape(problem.vehicle, n, 2 * SLOTS, SUBSTEPS)
    built = time.perf_counter()
    ocp = ocp_for(shape)
    build_time = time.perf_counter() - built
    sc = problem.scenario
    normals, offsets, drifts = interval_half_spaces(
        X0[:, :3], sc.obstacles, sc.clearance + CLEARANCE_MARGIN, SLOTS, REACH, moving, t0, T0)
    solution = ocp.solve(problem.start_state, u_start, problem.goal, problem.goal_radius,
                         sc.bounds_min, sc.bounds_max, normals, offsets, drifts, X0, U0, T0,
                         max(wall_time, 0.1), TRUST)
    stats: dict[str, Any] = {"ipopt_status": solution.status,
                             "ipopt_iterations": solution.iterations, "nodes": n,
                             "build_time_s": round(build_time, 3),
                             "solve_time_s": round(solution.solve_time, 3)}
    if not solution.success:
        stats.update(accepted=False, reason=f"IPOPT did not converge ({solution.status})")
        return None, stats
    flight = track(problem.vehicle, solution.states, solution.controls, solution.T, u_start)
    reason, figures = certify(problem, flight)
    stats.update(figures)
    if reason is not None:
        stats.update(accepted=False, reason=reason)
        return None, stats
    stats.update(accepted=True, optimised_duration_s=round(solution.T, 3))
    controls = np.vstack([flight.controls, flight.controls[-1:]])
    return Trajectory(flight.t, flight.states, controls), stats
