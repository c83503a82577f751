"""NPO end to end: pruning, multiple-shooting refinement, certificate and fallback."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rksp.dynamics.maneuvers import euler_rates
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.reference_numpy import rk4_step
from rksp.planner.core.outcome import PlanStatus
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario
from rksp.planner.pipeline import plan
from rksp.planner.rkp.planner import RKPSettings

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
    theta_rate, psi_rate = euler_rates(states)
    assert np.abs(theta_rate).max() <= 1.05 * VEHICLE.pitch_rate_max
    assert np.abs(psi_rate).max() <= 1.05 * VEHICLE.yaw_rate_max
    # every sample follows the model under its held control (independent numpy RK4)
    for k in range(0, len(t) - 1, max(1, len(t) // 200)):
        fine = states[k]
        for _ in range(4):
            fine = rk4_step(fine, controls[k], dt[k] / 4, VEHICLE)
        assert np.abs(fine[:3] - states[k + 1, :3]).max() < 1e-3


@pytest.mark.parametrize("name", ["open-water", "narrow-passage", "maze-like", "unknown-static"])
def test_refined_plans_are_accepted_and_flyable(name: str) -> None:
    raw, problem = load(name)
    result = plan(problem, RKPSettings(seed=0, time_budget=120.0))
    assert result.status is PlanStatus.EXACT
    stats = result.stats
    refinement = stats["refinement"]
    assert refinement["accepted"] is True, refinement
    assert refinement["ipopt_status"] == "Solve_Succeeded"
    assert refinement["max_tracking_deviation_m"] <= 2.0
    assert refinement["min_clearance_m"] >= raw["clearance"]
    assert stats["refined"]["duration_s"] <= stats["pruned"]["duration_s"]
    assert stats["pruned"]["duration_s"] <= stats["rkp"]["duration_s"]
    assert stats["pruning"]["stage2"]["waypoints"] <= stats["pruning"]["stage1"]["waypoints"]
    assert set(stats["timings"]) >= {"rkp_s", "prune_s", "build_s", "solve_s", "total_s"}
    assert_flyable(result.to_json(), raw)


def test_no_refine_returns_the_rkp_path() -> None:
    _, problem = load("open-water")
    refined = plan(problem, RKPSettings(seed=2), refine_path=True)
    raw_plan = plan(problem, RKPSettings(seed=2), refine_path=False)
    assert raw_plan.stats["refinement"]["reason"] == "skipped (--no-refine)"
    assert raw_plan.trajectory is not None and refined.trajectory is not None
    assert raw_plan.stats["duration_s"] == raw_plan.stats["rkp"]["duration_s"]
    assert refined.trajectory.duration < raw_plan.trajectory.duration


def test_budget_too_small_for_ipopt_falls_back_to_the_pruned_path() -> None:
    raw, problem = load("narrow-passage")
    # RKP has its full budget; IPOPT's wall-time limit is capped far below its need
    result = plan(problem, RKPSettings(seed=0), refine_budget=0.05)
    assert result.status is PlanStatus.EXACT
    refinement = result.stats["refinement"]
    assert refinement["accepted"] is False
    assert "IPOPT" in refinement["reason"]
    assert refinement["ipopt_status"] != "Solve_Succeeded"
    assert refinement["wall_time_limit_s"] == pytest.approx(0.1)  # floor of the limit
    assert result.stats["duration_s"] == pytest.approx(result.stats["pruned"]["duration_s"])
    assert "refined" not in result.stats
    assert check_trajectory(result.to_json()["trajectory"], raw) == []


def test_refinement_keeps_table1_limits_on_a_turning_problem() -> None:
    raw, problem = load("open-water")
    result = plan(problem, RKPSettings(seed=1))
    payload = result.to_json()
    pitch = max(abs(s["attitude"][1]) for s in payload["trajectory"])
    fins = max(max(abs(s["controls"]["rudder"]), abs(s["controls"]["elevator"]))
               for s in payload["trajectory"])
    assert pitch <= math.radians(12.0) + 1e-6
    assert fins <= math.radians(15.0) + 1e-9
    assert_flyable(payload, raw)
