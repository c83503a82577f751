"""The waypoint follower: closed-loop line-of-sight flights through waypoint lists."""

from __future__ import annotations

import numpy as np

from rksp.dynamics.compiled import C_BACKEND
from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.dynamics.state import THETA
from rksp.planner.core.problem import Goal
from rksp.planner.npo.follow import Flight, WaypointFollower
from tests.planner.npo import scenes


def _zigzag(los_sim: ClosedLoopSimulator) -> tuple[WaypointFollower, np.ndarray, Flight]:
    """The follower of the open scene, its start state and its flight of the zigzag."""
    problem = scenes.problem()
    follower = WaypointFollower(los_sim, problem.checker, problem.goal)
    s0 = los_sim.initial_state(problem.start_state)
    flight = follower.fly(s0, scenes.ZIGZAG[1:])
    assert flight is not None
    return follower, s0, flight


def test_the_follower_flies_a_waypoint_list_into_the_goal(los_sim: ClosedLoopSimulator) -> None:
    problem = scenes.problem()
    follower, _, flight = _zigzag(los_sim)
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


def test_a_compiled_flight_is_the_leg_by_leg_flight(los_sim: ClosedLoopSimulator) -> None:
    """Flown whole in compiled chunks or leg by leg, a flight is the same, sample for
    sample (the capture rules are one), and so are its captures; a refused flight is
    refused either way."""
    assert los_sim.backend == C_BACKEND
    problem = scenes.problem([scenes.SPHERE])
    follower = WaypointFollower(los_sim, problem.checker, problem.goal)
    s0 = los_sim.initial_state(problem.start_state)
    for waypoints in (scenes.AROUND[1:], scenes.AROUND[1:2], np.empty((0, 3))):
        whole = follower.fly(s0, waypoints)
        legs = follower._fly_legs(s0, waypoints, 10**9)
        assert (whole is None) == (legs is None)
        if whole is not None and legs is not None:
            assert np.array_equal(whole.states, legs.states)
            assert np.array_equal(whole.controls, legs.controls)
            assert whole.capture_index == legs.capture_index
            assert all(np.array_equal(a, b) for a, b in zip(whole.captures, legs.captures,
                                                             strict=True))
    zigzag = WaypointFollower(los_sim, scenes.problem().checker, problem.goal)
    whole = zigzag.fly(s0, scenes.ZIGZAG[1:])
    assert whole is not None and np.array_equal(
        whole.states, zigzag._fly_legs(s0, scenes.ZIGZAG[1:], 10**9).states)


def test_a_flight_never_takes_more_than_its_budget(los_sim: ClosedLoopSimulator) -> None:
    follower, s0, flight = _zigzag(los_sim)
    assert follower.fly(s0, scenes.ZIGZAG[1:], flight.steps) is not None
    assert follower.fly(s0, scenes.ZIGZAG[1:], flight.steps - 1) is None


def test_a_goal_with_a_heading_is_entered_on_it(los_sim: ClosedLoopSimulator) -> None:
    """The last target of a compiled flight is captured only on the goal's heading: a
    goal on the far side of a waypoint, with the heading of the way there, is entered;
    the same goal with the opposite heading is not (the vehicle circles it until the
    last leg's limit)."""
    problem = scenes.problem()
    s0 = los_sim.initial_state(problem.start_state)
    via = scenes.ZIGZAG[1:2]
    centre = via[0] + np.array([60.0, 0.0, 0.0])
    along = float(np.arctan2(*(centre - via[0])[1::-1]))
    entered = WaypointFollower(los_sim, problem.checker, Goal(centre, 8.0, along, 0.35))
    flight = entered.fly(s0, via)
    assert flight is not None
    off = np.angle(np.exp(1j * (flight.states[-1, 5] - along)))
    assert np.linalg.norm(flight.states[-1, :3] - centre) <= 8.0 and abs(off) <= 0.35
    backwards = WaypointFollower(los_sim, problem.checker,
                                 Goal(centre, 8.0, along + np.pi, 0.35))
    assert backwards.fly(s0, via) is None
