"""NPO end to end: pruning, multiple-shooting refinement, certificate and fallback."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rksp.dynamics.model import euler_rates
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.reference_numpy import rk4_step
from rksp.dynamics.simulator import NX, ClosedLoopSimulator
from rksp.dynamics.state import PHI, THETA, Q, R
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.outcome import PlanStatus, RefineStatus
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.npo.follow import WaypointFollower
from rksp.planner.npo.refine import NODE_COUNTS, node_count, ocp_shape, refine
from rksp.planner.npo.solver_cache import build_estimate_s, ocp_built, ocp_for
from rksp.planner.pipeline import plan
from rksp.planner.rkp.planner import RKPSettings
from tests.planner.npo import scenes
from tests.trajectory_check import check_trajectory

VEHICLE = VehicleParameters.default()


def load(name: str) -> tuple[dict, PlanningProblem]:
    raw = builtin_scenario(name)
    problem = build_problem(raw)
    assert isinstance(problem, PlanningProblem)
    return raw, problem


def assert_flyable(payload: dict, raw: dict) -> None:
    """Limits, rates and the zero-order-hold contract, checked independently."""
    samples = payload["trajectory"]
    assert check_trajectory(samples, raw) == []
    t = np.array([s["t"] for s in samples])
    states = np.array([[*s["position"], *s["attitude"], *s["velocity"], *s["rates"]]
                       for s in samples])
    controls = np.array([[s["controls"]["rudder"], s["controls"]["elevator"],
                          s["controls"]["thrust"]] for s in samples])
    dt = np.diff(t)
    fin_rate = np.abs(np.diff(controls[:, :2], axis=0)).max(axis=1) / dt
    assert fin_rate.max() <= VEHICLE.fin_rate_max * 1.01
    assert controls[:, 2].min() >= VEHICLE.thrust_min - 1e-9
    assert controls[:, 2].max() <= VEHICLE.thrust_max + 1e-9
    theta_rate, psi_rate = euler_rates(states[:, PHI], states[:, THETA], states[:, Q],
                                       states[:, R])
    assert np.abs(theta_rate).max() <= 1.05 * VEHICLE.pitch_rate_max
    assert np.abs(psi_rate).max() <= 1.05 * VEHICLE.yaw_rate_max
    # every sample follows the model under its held control (independent numpy RK4)
    for k in range(0, len(t) - 1, max(1, len(t) // 200)):
        fine = states[k]
        for _ in range(4):
            fine = rk4_step(fine, controls[k], dt[k] / 4, VEHICLE)
        assert np.abs(fine[:3] - states[k + 1, :3]).max() < 1e-3


@pytest.mark.parametrize("name", ["open-water", "narrow-passage", "unknown-static",
                                  # the longest path (~360 nodes): a benchmark-sized run
                                  pytest.param("maze-like", marks=pytest.mark.slow)])
def test_refined_plans_are_accepted_and_flyable(name: str, sim: ClosedLoopSimulator) -> None:
    raw, problem = load(name)
    result = plan(problem, RKPSettings(seed=0), Deadline.after(120.0), sim=sim)
    assert result.status is PlanStatus.EXACT
    stats = result.stats
    refinement = stats.refinement
    assert result.refinement is refinement.status is RefineStatus.REFINED, refinement
    assert refinement.reason == ""
    assert refinement.ipopt_return == "Solve_Succeeded"
    assert refinement.certificate is not None
    assert refinement.certificate.max_tracking_deviation_m <= 2.0
    assert refinement.certificate.min_clearance_m >= raw["clearance"]
    assert stats.refined is not None and stats.pruned is not None and stats.rkp_path is not None
    assert stats.refined.duration_s <= stats.pruned.duration_s
    assert stats.pruned.duration_s <= stats.rkp_path.duration_s
    assert stats.pruning is not None and stats.pruning.stage2 is not None
    assert stats.pruning.stage2.waypoints <= stats.pruning.stage1.waypoints
    timings = stats.timings
    assert None not in (timings.rkp_s, timings.prune_s, timings.build_s, timings.solve_s,
                        timings.total_s)
    assert_flyable(result.to_json(), raw)


def test_no_refine_returns_the_rkp_path(sim: ClosedLoopSimulator) -> None:
    _, problem = load("open-water")
    refined = plan(problem, RKPSettings(seed=2), Deadline.after(30.0), refine=True, sim=sim)
    raw_plan = plan(problem, RKPSettings(seed=2), Deadline.after(30.0), refine=False, sim=sim)
    assert raw_plan.refinement is raw_plan.stats.refinement.status is RefineStatus.NOT_REQUESTED
    assert raw_plan.trajectory is not None and refined.trajectory is not None
    assert raw_plan.stats.rkp_path is not None
    assert raw_plan.stats.duration_s == raw_plan.stats.rkp_path.duration_s
    assert refined.trajectory.duration < raw_plan.trajectory.duration


def test_budget_too_small_for_ipopt_falls_back_to_the_pruned_path(
        sim: ClosedLoopSimulator) -> None:
    raw, problem = load("narrow-passage")
    # RKP has its full budget; IPOPT's wall time is capped far below its need
    result = plan(problem, RKPSettings(seed=0), Deadline.after(30.0), sim=sim,
                  refine_budget=0.05)
    assert result.status is PlanStatus.EXACT
    refinement = result.stats.refinement
    assert result.refinement is refinement.status is RefineStatus.OUT_OF_TIME
    shape = ocp_shape(problem, refinement.nodes)
    if ocp_built(shape):         # built before (by another test in this process)
        assert "deadline" in refinement.reason
    else:                        # not started: the build alone takes longer than 0.05 s
        assert refinement.reason.startswith("too little time left to build the solver of"
                                            f" {refinement.nodes} intervals")
    assert refinement.ipopt_return != "Solve_Succeeded"
    assert refinement.wall_time_limit_s is not None and refinement.wall_time_limit_s <= 0.05
    assert result.stats.pruned is not None
    assert result.stats.duration_s == pytest.approx(result.stats.pruned.duration_s)
    assert result.stats.refined is None and refinement.optimised_duration_s is None
    assert check_trajectory(result.to_json()["trajectory"], raw) == []
    # the pruned path again, the solver now built: the deadline stops IPOPT itself
    assert result.trajectory is not None
    ocp_for(shape)
    u_start = sim.initial_state(problem.start_state)[NX:NX + 3]
    again = refine(problem, result.trajectory, u_start, Deadline.after(0.05))
    assert again.status is RefineStatus.OUT_OF_TIME and again.trajectory is None
    assert "IPOPT" in again.stats.reason
    assert again.stats.ipopt_return == "User_Requested_Stop"
    assert again.stats.solve_s is not None and again.stats.solve_s < 1.0


def test_refinement_keeps_table1_limits_on_a_turning_problem(sim: ClosedLoopSimulator) -> None:
    raw, problem = load("open-water")
    result = plan(problem, RKPSettings(seed=1), Deadline.after(30.0), sim=sim)
    payload = result.to_json()
    pitch = max(abs(s["attitude"][1]) for s in payload["trajectory"])
    fins = max(max(abs(s["controls"]["rudder"]), abs(s["controls"]["elevator"]))
               for s in payload["trajectory"])
    assert pitch <= math.radians(12.0) + 1e-6
    assert fins <= math.radians(15.0) + 1e-9
    assert_flyable(payload, raw)


def test_an_obstacle_free_path_is_refined(los_sim: ClosedLoopSimulator) -> None:
    problem = scenes.problem()
    follower = WaypointFollower(los_sim, problem.checker, problem.goal)
    s0 = los_sim.initial_state(problem.start_state)
    flight = follower.fly(s0, scenes.ZIGZAG[1:3])
    assert flight is not None
    warm = Trajectory(los_sim.dt * np.arange(len(flight.states)), flight.states,
                      np.vstack([flight.controls, flight.controls[-1:]]))
    result = refine(problem, warm, s0[NX:NX + 3], Deadline.after(30.0))
    assert result.status is RefineStatus.REFINED, result.stats.reason
    assert result.trajectory is not None and result.trajectory.duration < warm.duration
    certificate = result.stats.certificate
    assert certificate is not None and certificate.min_clearance_m is None
    assert certificate.max_tracking_deviation_m <= 2.0
    assert result.stats.optimised_duration_s is not None
    assert result.stats.nodes == node_count(warm.duration) in NODE_COUNTS


def test_node_counts_are_the_nearest_fixed_shape_to_five_second_intervals() -> None:
    assert node_count(335.0) == 64            # 67 wanted
    assert node_count(1800.0) == 384          # 360 wanted
    assert node_count(1.0) == 10 and node_count(1e6) == 600
    for duration in np.linspace(60.0, 2900.0, 300):
        spacing = duration / node_count(duration)
        assert 4.3 <= spacing <= 5.8, (duration, spacing)


def test_a_solver_build_that_cannot_end_in_time_is_not_started(
        sim: ClosedLoopSimulator) -> None:
    """The build cannot be interrupted: with less time left than it takes, the refinement
    ends at once, OUT_OF_TIME, and nothing is built."""
    _, problem = load("open-water")
    result = plan(problem, RKPSettings(seed=0), Deadline.after(30.0), sim=sim, refine=False)
    assert result.trajectory is not None
    nodes = 77                                 # no bucket of NODE_COUNTS: never built
    assert nodes not in NODE_COUNTS and not ocp_built(ocp_shape(problem, nodes))
    u_start = sim.initial_state(problem.start_state)[NX:NX + 3]
    refinement = refine(problem, result.trajectory, u_start,
                        Deadline.after(0.5 * build_estimate_s(ocp_shape(problem, nodes))),
                        nodes=nodes)
    assert refinement.status is RefineStatus.OUT_OF_TIME and refinement.trajectory is None
    assert refinement.stats.reason.startswith("too little time left to build the solver")
    assert refinement.stats.build_s is None and not ocp_built(ocp_shape(problem, nodes))
