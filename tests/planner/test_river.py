"""The river case: a plan made knowing the current beats one made in still water and then
flown in the current, and plans in a current stay flyable by the tests' own checker."""

from __future__ import annotations

import copy
from functools import lru_cache

import numpy as np
import pytest

from rksp.dynamics.actuators import trimmed
from rksp.dynamics.tracking import track_reference
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.objective import Objective, ObjectiveKind
from rksp.planner.core.outcome import PlanStatus, RefineStatus
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario
from rksp.planner.pipeline import PlanResult, plan
from rksp.planner.rkp.planner import RKPSettings
from tests.trajectory_check import check_trajectory

RIVER = "river-crossing"


def _problem(with_current: bool) -> PlanningProblem:
    raw = copy.deepcopy(builtin_scenario(RIVER))
    if not with_current:
        del raw["current"]
    problem = build_problem(raw, Objective(ObjectiveKind.CRUISE))
    assert isinstance(problem, PlanningProblem), problem
    return problem


@lru_cache(maxsize=2)
def _planned(with_current: bool) -> PlanResult:
    result = plan(_problem(with_current), RKPSettings(seed=0), Deadline.after(90.0))
    assert result.status is PlanStatus.EXACT
    assert result.refinement is RefineStatus.REFINED, result.stats.refinement.reason
    return result


def _arrival(problem: PlanningProblem, t: np.ndarray, states: np.ndarray) -> float | None:
    inside = np.nonzero(problem.goal.reached(states))[0]
    return float(t[inside[0]]) if len(inside) else None


@pytest.mark.slow   # two whole plans and two flights of the river: bench.river's run
def test_the_plan_that_knows_the_current_arrives_measurably_sooner() -> None:
    in_current = _problem(True)
    aware, unaware = _planned(True), _planned(False)
    assert aware.trajectory is not None and unaware.trajectory is not None
    aware_eta = _arrival(in_current, aware.trajectory.t, aware.trajectory.states)
    # the still-water plan flown in the river by the same LQR tracker the certificate uses
    plan_still = unaware.trajectory
    x0 = plan_still.states[0]
    flown, _ = track_reference(in_current.vehicle, x0,
                               trimmed(in_current.vehicle, x0, in_current.current),
                               plan_still.t, plan_still.states, plan_still.controls,
                               current=in_current.current)
    unaware_eta = _arrival(in_current, plan_still.t, flown)
    assert aware_eta is not None and unaware_eta is not None
    assert aware_eta <= 0.98 * unaware_eta, (aware_eta, unaware_eta)


def test_the_plan_in_the_current_flies_with_the_current() -> None:
    result = _planned(True)
    assert result.trajectory is not None
    water = result.trajectory.water_velocity
    ground = result.trajectory.states[:, 6:9]
    in_band = (result.trajectory.states[:, 0] > 210.0) & (result.trajectory.states[:, 0] < 290.0)
    assert in_band.any()
    # in the band the velocity over ground and through the water differ by the current
    np.testing.assert_allclose(np.linalg.norm(ground[in_band] - water[in_band], axis=1), 0.5,
                               atol=1e-6)
    # before the band (still water) they are the same
    before = result.trajectory.states[:, 0] < 150.0
    np.testing.assert_allclose(ground[before], water[before], atol=1e-9)


def test_plans_in_the_current_pass_the_independent_trajectory_check() -> None:
    payload = _planned(True).to_json()
    assert check_trajectory(payload["trajectory"], builtin_scenario(RIVER)) == []
