"""The waypoint follower: closed-loop line-of-sight flights through waypoint lists."""

from __future__ import annotations

import numpy as np

from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.dynamics.state import THETA
from rksp.planner.npo.follow import WaypointFollower
from tests.planner.npo import scenes


def test_the_follower_flies_a_waypoint_list_into_the_goal(los_sim: ClosedLoopSimulator) -> None:
    problem = scenes.problem()
    follower = WaypointFollower(los_sim, problem.checker, problem.goal)
    s0 = los_sim.initial_state(problem.start_state)
    flight = follower.fly(s0, scenes.ZIGZAG[1:])
    assert flight is not None
    # one capture per waypoint, then the goal's
    assert len(flight.captures) == len(flight.capture_index) == len(scenes.ZIGZAG)
    assert list(flight.capture_index) == sorted(flight.capture_index)
    assert flight.capture_index[-1] == flight.steps == len(flight.states) - 1
    for i, waypoint in enumerate(scenes.ZIGZAG[1:]):
        captured = flight.captures[i][:3]
        assert np.array_equal(flight.states[flight.capture_index[i]], flight.captures[i][:12])
        assert np.linalg.norm(captured[:2] - waypoint[:2]) <= 3 * follower.capture
    assert problem.goal.reached(flight.states[-1:])[0]
    assert not problem.goal.reached(flight.states[:-1]).any()
    assert problem.checker.valid_prefix(flight.states[:, :3]) == len(flight.states)
    assert np.abs(flight.states[:, THETA]).max() <= los_sim.params.pitch_cmd_max
    # the waypoints bend the path: it is longer than the straight line
    length = np.linalg.norm(np.diff(flight.states[:, :3], axis=0), axis=1).sum()
    assert length > 1.1 * np.linalg.norm(problem.goal.position - scenes.ZIGZAG[0])


def test_the_follower_refuses_a_leg_through_an_obstacle(los_sim: ClosedLoopSimulator) -> None:
    problem = scenes.problem([scenes.SPHERE])
    follower = WaypointFollower(los_sim, problem.checker, problem.goal)
    s0 = los_sim.initial_state(problem.start_state)
    assert follower.fly(s0, np.empty((0, 3))) is None          # straight through the rock
    assert follower.fly(s0, scenes.AROUND[1:2]) is None        # its last leg hits it
    beyond = np.array([260.0, 100.0, 30.0])
    assert follower.fly_leg(s0, beyond, False, 10**6) is None  # one leg through it
    clear = follower.fly_leg(s0, scenes.AROUND[1], False, 10**6)
    assert clear is not None and np.linalg.norm(clear[0][-1, :2] - scenes.AROUND[1, :2]) <= 24.0
    around = follower.fly(s0, scenes.AROUND[1:])
    assert around is not None
    assert problem.checker.valid_prefix(around.states[:, :3]) == len(around.states)
