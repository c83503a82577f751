"""Re-planning from the vehicle's measured state: within tolerance the plan stands; a few
metres off, the plan's rest is flown back onto it from there; far off, LRK plans from
the measured state to the goal."""

from __future__ import annotations

import numpy as np
import pytest

from rksp.planner.core.deadline import Deadline
from rksp.planner.core.outcome import ReplanStatus
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.lrk.measured import Deviation, Reanchored, reanchor, replan_from_measured
from rksp.planner.lrk.replanner import Replanner
from rksp.planner.lrk.update import ObstacleUpdate, ReplanMethod
from rksp.planner.pipeline import plan
from rksp.planner.rkp.planner import RKPSettings

T_NOW = 40.0


@pytest.fixture(scope="module")
def setting() -> tuple[PlanningProblem, Trajectory, Replanner]:
    problem = build_problem(builtin_scenario("open-water"))
    assert isinstance(problem, PlanningProblem)
    result = plan(problem, RKPSettings(seed=1), Deadline.after(30.0), refine=False)
    assert result.trajectory is not None
    return problem, result.trajectory, Replanner(problem, budget=5.0, refine=False)


def _state_at(traj: Trajectory, t: float) -> np.ndarray:
    i = int(np.searchsorted(traj.t, t, side="right")) - 1
    return traj.states[i].copy()


def test_a_state_within_tolerance_leaves_the_plan_as_it_is(setting) -> None:
    _problem, traj, replanner = setting
    measured = _state_at(traj, T_NOW)
    measured[1] += 0.5                                   # half a metre east of the plan
    off = reanchor(replanner, traj, T_NOW, measured, ObstacleUpdate())
    assert isinstance(off, Deviation) and off.within_tolerance
    assert off.position_m == pytest.approx(0.5)
    result = replan_from_measured(replanner, traj, 1, T_NOW, ObstacleUpdate(), measured)
    assert result.status is ReplanStatus.STILL_VALID and result.version == 1


def test_a_vehicle_metres_off_its_plan_is_flown_back_onto_it(setting) -> None:
    _problem, traj, replanner = setting
    measured = _state_at(traj, T_NOW)
    measured[1] += 6.0                                   # six metres east
    measured[5] += np.deg2rad(5.0)                       # and heading 5 deg further east
    anchored = reanchor(replanner, traj, T_NOW, measured, ObstacleUpdate())
    assert isinstance(anchored, Reanchored)
    assert anchored.rejoined_after_s > 0.0
    result = replan_from_measured(replanner, traj, 1, T_NOW, ObstacleUpdate(), measured)
    assert result.status is ReplanStatus.REPLANNED and result.version == 2
    assert result.method is ReplanMethod.TRACK_BACK
    new = result.trajectory
    i = int(np.searchsorted(new.t, T_NOW, side="right")) - 1
    np.testing.assert_allclose(new.states[i], measured)  # it starts where the vehicle is
    np.testing.assert_allclose(new.states[:i], traj.states[:i])   # history is kept
    assert np.linalg.norm(new.states[-1, :3] - traj.states[-1, :3]) < 1.0  # back on it
    assert result.stats.flyability is not None and result.stats.flyability.passed


def test_a_vehicle_far_off_its_plan_gets_a_plan_from_where_it_is(setting) -> None:
    problem, traj, replanner = setting
    measured = _state_at(traj, T_NOW)
    measured[0] += 60.0                                  # sixty metres north of its plan
    measured[5] += np.deg2rad(90.0)                      # heading across it
    anchored = reanchor(replanner, traj, T_NOW, measured, ObstacleUpdate())
    assert not isinstance(anchored, Deviation)
    result = replan_from_measured(replanner, traj, 1, T_NOW, ObstacleUpdate(), measured,
                                  Deadline.after(10.0))
    assert result.status in (ReplanStatus.REPLANNED, ReplanStatus.NO_SAFE_REPLAN)
    new = result.trajectory
    i = int(np.searchsorted(new.t, T_NOW, side="right")) - 1
    np.testing.assert_allclose(new.states[i], measured)  # from where the vehicle is
    if result.status is ReplanStatus.REPLANNED:
        assert problem.goal.contains(result.trajectory.states[-1])


def test_a_measured_state_must_be_twelve_finite_numbers(setting) -> None:
    _, traj, replanner = setting
    with pytest.raises(ValueError, match="12 finite"):
        reanchor(replanner, traj, T_NOW, np.full(12, np.nan), ObstacleUpdate())
