"""What every kinematic peer's path must keep, whichever OMPL implementation made it."""

from __future__ import annotations

import numpy as np
import pytest

from bench.harness.judge import fly_kinematic
from bench.harness.peers import PeerResult
from rksp.planner.core.problem import PlanningProblem


def assert_kinematic_path_kept(result: PeerResult, problem: PlanningProblem) -> None:
    """The reduced model's limits (pitch, yaw rate, constant surge), the goal reached,
    and the path flown by our closed-loop vehicle into the goal and verified."""
    vehicle = problem.vehicle
    yaw, pitch = result.states[:, 3], result.states[:, 4]
    assert np.abs(pitch).max() <= vehicle.pitch_cmd_max + 1e-9
    yaw_rate = np.abs(np.angle(np.exp(1j * np.diff(yaw)))) / result.dt
    assert yaw_rate.max() <= vehicle.yaw_rate_max * (1 + 1e-6)
    speed = np.linalg.norm(np.diff(result.states[:, :3], axis=0), axis=1) / result.dt
    assert speed == pytest.approx(vehicle.cruise_speed, rel=1e-3)
    assert problem.goal.contains(result.states[-1, :3])
    verdict = fly_kinematic(result, problem)
    assert verdict.trajectory is not None
    assert problem.goal.contains(verdict.trajectory.states[-1])
    assert verdict.verified, verdict.reason
