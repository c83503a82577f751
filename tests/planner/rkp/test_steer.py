"""Steer (Algorithm 2): edges of the closed-loop vehicle, cut before violations."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pytest

from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.dynamics.state import PSI, THETA, R
from rksp.planner.core.flyability import motion_failures
from rksp.planner.core.problem import Goal
from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import MovingObstacle, ValidityChecker, space_time_gaps
from rksp.planner.rkp.motion import MotionValidator
from rksp.planner.rkp.steer import Steer

LOW, HIGH = np.array([0.0, 0.0, 0.0]), np.array([500.0, 500.0, 60.0])
FAR_GOAL = Goal(np.array([480.0, 480.0, 30.0]), 5.0)


def start_state(sim: ClosedLoopSimulator, heading: float = 0.0) -> np.ndarray:
    x = np.zeros(12)
    x[0:3], x[PSI], x[6] = [100.0, 100.0, 30.0], heading, sim.params.cruise_speed
    return sim.initial_state(x)


def steer_in(sim: ClosedLoopSimulator, obstacles: Sequence[Obstacle] = (),
             moving: tuple[MovingObstacle, ...] = (), goal: Goal = FAR_GOAL) -> Steer:
    checker = ValidityChecker(list(obstacles), 2.0, LOW, HIGH)
    return Steer(sim, MotionValidator(checker, moving), 40.0, goal)


def test_free_edge_covers_one_step_and_is_the_simulation(sim: ClosedLoopSimulator) -> None:
    s0 = start_state(sim)
    grown = steer_in(sim)(s0, np.array([300.0, 100.0, 30.0]))
    assert grown.edge is not None and not grown.reached_goal
    travelled = np.linalg.norm(grown.edge.states[-1, :3] - grown.edge.states[0, :3])
    assert 40.0 <= travelled < 40.0 + 2 * sim.params.cruise_speed * sim.dt
    # the edge is exactly the closed-loop rollout from the vertex
    roll = sim.rollout(s0, steer_in(sim).reference(s0, np.array([300.0, 100.0, 30.0])),
                       len(grown.edge.controls))
    assert np.array_equal(roll.states, grown.edge.states)
    assert np.array_equal(roll.closed_loop[-1], grown.edge.closed_loop)


def test_heading_command_is_limited_to_30_deg(sim: ClosedLoopSimulator) -> None:
    s0 = start_state(sim)
    behind = np.array([0.0, 100.0, 30.0])   # bearing 180 deg from a vehicle heading 0
    reference = steer_in(sim).reference(s0, behind)
    assert abs(reference[0]) == pytest.approx(math.radians(30.0))
    assert reference[2] == sim.params.cruise_speed


def test_depth_command_stays_inside_the_bounds(sim: ClosedLoopSimulator) -> None:
    reference = steer_in(sim).reference(start_state(sim), np.array([300.0, 100.0, 80.0]))
    assert reference[1] == pytest.approx(HIGH[2] - 2.0)


def test_edge_into_an_obstacle_is_cut_three_seconds_before(sim: ClosedLoopSimulator) -> None:
    wall = Obstacle("wall", "box", np.array([125.0, 100.0, 30.0]), size=np.array([4.0, 80, 80]))
    steer = steer_in(sim, [wall])
    grown = steer(start_state(sim), np.array([300.0, 100.0, 30.0]))
    assert grown.edge is not None
    full = sim.rollout(start_state(sim), steer.reference(start_state(sim),
                                                          np.array([300.0, 100.0, 30.0])), 300)
    first_bad = steer.motion.static_prefix(full.states[:, :3])
    assert len(grown.edge.controls) == first_bad - 1 - round(3.0 / sim.dt)
    assert steer.motion.static_prefix(grown.edge.states[:, :3]) == len(grown.edge.states)


def test_edge_that_keeps_too_little_is_refused(sim: ClosedLoopSimulator) -> None:
    wall = Obstacle("wall", "box", np.array([108.0, 100.0, 30.0]), size=np.array([4.0, 80, 80]))
    assert steer_in(sim, [wall])(start_state(sim), np.array([300.0, 100.0, 30.0])).edge is None


def test_edge_is_cut_before_a_moving_obstacle_in_space_time(sim: ClosedLoopSimulator) -> None:
    # a sphere crossing the path from the side reaches it about 15 s after t = 50 s
    crossing = MovingObstacle(Obstacle("boat", "sphere", np.array([123.0, 130.0, 30.0]),
                                       radius=3.0, velocity=np.array([0.0, -2.0, 0.0])), 50.0)
    steer = steer_in(sim, moving=(crossing,))
    target = np.array([300.0, 100.0, 30.0])
    grown = steer(start_state(sim), target, t_start=50.0)
    assert grown.edge is not None
    t = 50.0 + sim.dt * np.arange(len(grown.edge.states))
    assert space_time_gaps(t, grown.edge.states[:, :3], crossing).min() >= 2.0
    # the same edge at another time does not meet the obstacle and is a full step
    later = steer(start_state(sim), target, t_start=500.0)
    assert later.edge is not None and len(later.edge.controls) > len(grown.edge.controls)


def test_goal_edge_ends_at_its_first_state_inside(sim: ClosedLoopSimulator) -> None:
    goal = Goal(np.array([125.0, 100.0, 30.0]), 5.0)
    grown = steer_in(sim, goal=goal)(start_state(sim), goal.position)
    assert grown.reached_goal and grown.edge is not None
    inside = goal.reached(grown.edge.states)
    assert inside[-1] and not inside[:-1].any()


def test_headed_goal_needs_the_heading(sim: ClosedLoopSimulator) -> None:
    goal = Goal(np.array([125.0, 100.0, 30.0]), 5.0, heading=math.pi / 2)
    grown = steer_in(sim, goal=goal)(start_state(sim), goal.position)
    assert grown.edge is not None and not grown.reached_goal


def test_steep_dive_is_cut_before_the_pitch_limit(sim: ClosedLoopSimulator) -> None:
    steer = steer_in(sim)
    grown = steer(start_state(sim), np.array([140.0, 100.0, 58.0]))
    assert grown.edge is not None
    assert np.abs(grown.edge.states[:, THETA]).max() <= sim.params.pitch_cmd_max


def _as_trajectory(states: np.ndarray, controls: np.ndarray, dt: float) -> Trajectory:
    return Trajectory(dt * np.arange(len(states)), states, np.vstack([controls, controls[-1:]]))


def test_an_edge_reversing_a_hard_turn_stops_short_of_the_euler_rate_limits(
        sim: ClosedLoopSimulator) -> None:
    """From a state turning left at 0.8 of the yaw-rate limit, steered hard right, the raw
    rollout overshoots the limit 2.4 s in (the autopilot's reversal), so no edge is kept
    (3 s of backoff); steered on to the left, the whole edge is within the limits."""
    x = np.zeros(12)
    x[0:3], x[6] = [100.0, 100.0, 30.0], sim.params.cruise_speed
    x[R] = 0.8 * sim.params.yaw_rate_max                    # turning left (z down: +r)
    s0 = sim.initial_state(x)
    steer = steer_in(sim)
    right, left = np.array([100.0, 0.0, 30.0]), np.array([0.0, 100.0, 30.0])
    roll = sim.rollout(s0, steer.reference(s0, right), steer.n_steps)
    assert motion_failures(_as_trajectory(roll.states, roll.controls, sim.dt),
                           sim.params) is not None
    assert steer(s0, right).edge is None
    on = steer(s0, left).edge
    assert on is not None and len(on.states) > steer.n_steps // 2
    assert motion_failures(_as_trajectory(on.states, on.controls, sim.dt), sim.params) is None
