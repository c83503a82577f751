"""NPO pruning (stages 1 and 2) on hand-made waypoint paths, within a deadline."""

from __future__ import annotations

import numpy as np

from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.dynamics.state import PSI, THETA
from rksp.planner.core.deadline import Deadline, clock
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.trajectory import Trajectory, Waypoints
from rksp.planner.npo.follow import WaypointFollower
from rksp.planner.npo.prune import PrunedPath, prune
from tests.planner.npo import scenes


def tree_path(sim: ClosedLoopSimulator, problem: PlanningProblem, points: np.ndarray,
              vertex_states: bool) -> tuple[Trajectory, Waypoints]:
    """``points`` flown by the follower, given as RKP gives its path: the trajectory and its
    vertices (headings and times at the captures, and their closed-loop states if asked)."""
    follower = WaypointFollower(sim, problem.checker, problem.goal)
    s0 = sim.initial_state(problem.start_state)
    flight = follower.fly(s0, points[1:])
    assert flight is not None
    trajectory = Trajectory(sim.dt * np.arange(len(flight.states)), flight.states,
                            np.vstack([flight.controls, flight.controls[-1:]]))
    at = (s0, *flight.captures[:-1])
    times = sim.dt * np.array([0, *flight.capture_index[:-1]])
    closed_loop = np.array(at) if vertex_states else None
    return trajectory, Waypoints(points, np.array([s[PSI] for s in at]), times, closed_loop)


def assert_valid(problem: PlanningProblem, path: PrunedPath) -> None:
    states = path.flight.states
    assert problem.checker.valid_prefix(states[:, :3]) == len(states)
    assert np.abs(states[:, THETA]).max() <= problem.vehicle.pitch_cmd_max
    assert problem.goal.reached(states[-1:])[0]


def test_pruning_shortens_a_zigzag_and_keeps_it_valid(los_sim: ClosedLoopSimulator) -> None:
    problem = scenes.problem()
    rkp, waypoints = tree_path(los_sim, problem, scenes.ZIGZAG, vertex_states=False)
    path, stats = prune(problem, rkp, waypoints, Deadline.never())
    assert stats.started_from == "waypoints flown by the follower" and not stats.cut_short
    assert stats.before.duration_s == round(rkp.duration, 3)
    assert stats.stage2 is not None
    assert stats.stage2.duration_s <= stats.stage1.duration_s <= stats.before.duration_s
    assert stats.stage2.duration_s < 0.9 * stats.before.duration_s
    assert stats.stage2.waypoints == len(path.waypoints) < len(scenes.ZIGZAG)
    assert np.array_equal(path.waypoints[0], scenes.ZIGZAG[0])
    assert_valid(problem, path)


def test_a_shortcut_through_an_obstacle_is_refused(los_sim: ClosedLoopSimulator) -> None:
    problem = scenes.problem([scenes.SPHERE])
    rkp, waypoints = tree_path(los_sim, problem, scenes.AROUND, vertex_states=True)
    follower = WaypointFollower(los_sim, problem.checker, problem.goal)
    start = los_sim.initial_state(problem.start_state)
    assert follower.fly(start, np.empty((0, 3))) is None    # the straight shortcut hits the rock
    path, stats = prune(problem, rkp, waypoints, Deadline.never())
    assert len(path.waypoints) >= 2 and not stats.cut_short
    assert stats.stage2 is not None and stats.stage2.duration_s <= stats.before.duration_s
    assert_valid(problem, path)
    rock = np.array(scenes.SPHERE["center"])
    distance = np.linalg.norm(path.flight.states[:, :3] - rock, axis=1) - scenes.SPHERE["radius"]
    assert distance.min() >= problem.scenario.clearance


def test_a_passed_deadline_stops_pruning_and_says_so(los_sim: ClosedLoopSimulator) -> None:
    problem = scenes.problem()
    for vertex_states in (True, False):
        rkp, waypoints = tree_path(los_sim, problem, scenes.ZIGZAG, vertex_states)
        path, stats = prune(problem, rkp, waypoints, Deadline(clock()))
        assert stats.cut_short
        # no shortcut was tried: neither stage changed the path (a stage cut short before
        # stage 2 leaves no stage 2 figures)
        assert stats.stage1 == stats.before and stats.stage2 in (None, stats.before)
        assert len(path.waypoints) == len(scenes.ZIGZAG) and path.steps == len(rkp.t) - 1
        assert stats.started_from == ("the RKP trajectory" if vertex_states
                                      else "waypoints flown by the follower")
        assert_valid(problem, path)
