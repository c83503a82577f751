"""Trajectories, path figures and the one JSON rendering of results."""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from rksp.planner.core.outcome import PlanStatus, RefineStatus
from rksp.planner.core.trajectory import (
    PathFigures,
    Trajectory,
    Waypoints,
    concatenate,
    json_value,
)


def straight(n: int = 11, dt: float = 0.1, speed: float = 1.5) -> Trajectory:
    states = np.zeros((n, 12))
    states[:, 0] = speed * dt * np.arange(n)
    states[:, 6] = speed
    return Trajectory(dt * np.arange(n), states, np.tile([0.0, 0.0, 10.0], (n, 1)))


def test_figures_of_a_straight_run() -> None:
    traj = straight()
    assert traj.duration == 1.0
    assert np.isclose(traj.length, 1.5)
    assert PathFigures.of(traj, 3) == PathFigures(1.0, 1.5, 3)


def test_concatenated_edges_share_their_joints() -> None:
    a, b = straight(6), straight(6)
    b_states = b.states.copy()
    b_states[:, 0] += a.states[-1, 0]
    joined = concatenate([(a.states, a.controls[:-1]), (b_states, b.controls[:-1])], 0.1)
    assert len(joined.t) == 11 and np.allclose(joined.states, straight().states)
    assert np.allclose(np.diff(joined.t), 0.1)


@dataclass(frozen=True)
class _Inner:
    status: RefineStatus
    values: np.ndarray


@dataclass(frozen=True)
class _Outer:
    status: PlanStatus
    inner: _Inner | None
    count: np.int64
    pair: tuple[float, float]
    trajectory: Trajectory
    waypoints: Waypoints
    hidden: np.ndarray = field(default_factory=lambda: np.zeros(3), metadata={"json": False})


def test_json_value_renders_results_as_plain_json() -> None:
    traj = straight(3)
    waypoints = Waypoints(np.zeros((2, 3)), np.array([0.0, 1.0]), np.array([0.0, 0.2]))
    outer = _Outer(PlanStatus.EXACT, _Inner(RefineStatus.OUT_OF_TIME, np.array([1.0, 2.0])),
                   np.int64(7), (0.5, 1.5), traj, waypoints)
    value = json_value(outer)
    assert json.loads(json.dumps(value)) == value
    assert value["status"] == "EXACT" and value["inner"]["status"] == "OUT_OF_TIME"
    assert value["inner"]["values"] == [1.0, 2.0] and value["count"] == 7
    assert value["pair"] == [0.5, 1.5] and "hidden" not in value
    assert value["trajectory"] == traj.to_samples()
    assert value["trajectory"][1]["controls"] == {"rudder": 0.0, "elevator": 0.0,
                                                  "thrust": 10.0}
    assert value["waypoints"][1] == {"position": [0.0, 0.0, 0.0], "yaw": 1.0, "t": 0.2}
    assert json_value(_Outer(PlanStatus.TIMEOUT, None, np.int64(0), (0, 0), traj,
                             waypoints))["inner"] is None
