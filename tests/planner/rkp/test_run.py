"""The run along the guide that RKP tries before its tree: where it reaches the goal its
chain is the path (every edge flown and checked as the tree's are), and where it stops
the tree grows exactly as without it."""

from __future__ import annotations

import numpy as np
import pytest

from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.planner.core.deadline import Deadline, clock
from rksp.planner.core.outcome import PlanStatus
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario
from rksp.planner.rkp import run as run_module
from rksp.planner.rkp.guide import Guide, guide_path
from rksp.planner.rkp.motion import MotionValidator
from rksp.planner.rkp.planner import RKPlanner, RKPProgress, RKPSettings
from rksp.planner.rkp.run import RUN_STRETCH, RUN_WAYPOINT_EVERY, Run, run_along, sparse_waypoints
from rksp.planner.rkp.steer import Steer
from rksp.planner.rkp.tree import Tree


def _problem(name: str) -> PlanningProblem:
    problem = build_problem(builtin_scenario(name))
    assert isinstance(problem, PlanningProblem)
    return problem


def test_sparse_waypoints_keep_every_fourth_vertex_the_root_and_the_last() -> None:
    assert RUN_WAYPOINT_EVERY == 4
    assert sparse_waypoints(list(range(10))) == [0, 4, 8, 9]
    assert sparse_waypoints(list(range(9))) == [0, 4, 8]
    assert sparse_waypoints([0, 1]) == [0, 1]
    assert sparse_waypoints([0]) == [0]


def _guide(problem: PlanningProblem) -> Guide:
    checker = problem.checker
    guide = guide_path(checker.bounds_min, checker.bounds_max, checker.obstacles,
                       checker.clearance, problem.start_state[:3], problem.goal.position)
    assert guide is not None
    return guide


def _run_on(problem: PlanningProblem) -> tuple[Tree, Steer, Run]:
    sim = ClosedLoopSimulator(problem.vehicle, current=problem.current)
    guide = _guide(problem)
    steer = Steer(sim, MotionValidator(problem.checker), 40.0, problem.goal)
    tree = Tree(sim.initial_state(problem.start_state), cell=40.0)
    return tree, steer, run_along(steer, tree, guide, 150.0, Deadline.after(30.0))


def test_a_run_in_open_water_is_a_chain_of_valid_edges_into_the_goal() -> None:
    problem = _problem("open-water")
    tree, _steer, run = _run_on(problem)
    assert run.reached is not None
    branch = tree.branch(run.reached)
    assert branch == list(range(len(tree)))                 # a chain: no branching
    assert problem.goal.reached(tree.closed_loop[branch[-1]][None, :]).all()
    for i in branch[1:]:
        edge = tree.edges[i]
        assert edge is not None
        positions = edge.states[:, :3]
        assert problem.checker.valid_prefix(positions) == len(positions)
        # each edge starts where its parent ended
        assert np.allclose(edge.states[0, :3], tree.position(tree.parent[i]))
    assert run.steers >= len(tree) - 1


def test_a_run_past_its_deadline_steers_nothing() -> None:
    problem = _problem("open-water")
    sim = ClosedLoopSimulator(problem.vehicle, current=problem.current)
    checker = problem.checker
    guide = guide_path(checker.bounds_min, checker.bounds_max, checker.obstacles,
                       checker.clearance, problem.start_state[:3], problem.goal.position)
    assert guide is not None
    tree = Tree(sim.initial_state(problem.start_state), cell=40.0)
    run = run_along(Steer(sim, MotionValidator(checker), 40.0, problem.goal), tree, guide,
                    150.0, Deadline(clock()))
    assert run.reached is None and run.steers == 0 and len(tree) == 1


def test_a_run_through_a_maze_ends_once_it_could_no_longer_be_kept(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """In the maze the run backs up many times and, let go on (a looser bound, more
    steers), gets to the goal 7 % longer than the guide: it would not be kept
    (RUN_STRETCH).  It ends as soon as its flown length plus the guide ahead passes that
    bound, after fewer than half the steers."""
    problem = _problem("maze-like")
    tree, _steer, run = _run_on(problem)
    assert run.reached is None
    inside = [i for i in range(len(tree))
              if problem.goal.reached(tree.closed_loop[i][None, :]).all()]
    assert not inside                                     # it ended before the goal
    assert RUN_STRETCH < 1.07
    monkeypatch.setattr(run_module, "RUN_STRETCH", 1.10)
    monkeypatch.setattr(run_module, "RUN_STEERS", 3)
    tree_on, _, run_on = _run_on(problem)
    assert run_on.reached is not None                     # with a looser bound it got there
    edges = [tree_on.edges[i] for i in tree_on.branch(run_on.reached)[1:]]
    length = sum(float(np.linalg.norm(np.diff(e.states[:, :3], axis=0), axis=1).sum())
                 for e in edges if e is not None)
    assert length > RUN_STRETCH * _guide(problem).length  # and was too long to keep
    assert run.steers < run_on.steers / 2


def test_the_planner_returns_the_run_with_sparse_waypoints_on_its_trajectory() -> None:
    problem = _problem("open-water")
    reports: list[RKPProgress] = []
    result = RKPlanner(problem, RKPSettings(seed=3)).solve(Deadline.after(30.0), reports.append)
    stats = result.stats
    assert result.status is PlanStatus.EXACT and stats.run_reached
    assert stats.run_steers == stats.iterations >= stats.vertices - 1
    assert result.trajectory is not None and result.waypoints is not None
    kept = len(result.waypoints.positions)
    assert kept == len(sparse_waypoints(list(range(stats.vertices)))) < stats.vertices
    assert stats.path is not None and stats.path.waypoints == kept
    # every waypoint is a state of the trajectory, at its time
    rows = np.round(result.waypoints.times / 0.1).astype(int)
    assert np.allclose(result.trajectory.states[rows, :3], result.waypoints.positions)
    assert result.waypoints.closed_loop is not None
    assert np.allclose(result.waypoints.closed_loop[:, :3], result.waypoints.positions)
    assert reports and reports[-1].vertices == stats.vertices
    # how near the goal centre the run's last vertex is, inside the goal ball
    gap = float(np.linalg.norm(result.waypoints.positions[-1] - problem.goal.position))
    assert 0.0 < stats.best_distance_to_goal_m == pytest.approx(gap, abs=1e-3)
    assert stats.best_distance_to_goal_m <= problem.goal.radius
    assert reports[-1].best_distance_m == stats.best_distance_to_goal_m
    # the same seed gives the same run: it draws no random number
    again = RKPlanner(problem, RKPSettings(seed=7)).solve(Deadline.after(30.0))
    assert again.trajectory is not None
    assert np.array_equal(again.trajectory.states, result.trajectory.states)


@pytest.mark.parametrize("name", ["maze-like", "narrow-passage"])
def test_where_the_run_stops_the_tree_is_the_one_grown_without_it(name: str) -> None:
    problem = _problem(name)
    sim = ClosedLoopSimulator(problem.vehicle, current=problem.current)
    with_run = RKPlanner(problem, RKPSettings(seed=1), sim).solve(Deadline.after(30.0))
    without = RKPlanner(problem, RKPSettings(seed=1, guide_run=False), sim
                        ).solve(Deadline.after(30.0))
    assert with_run.status is without.status is PlanStatus.EXACT
    assert with_run.stats.run_steers > 0 and not with_run.stats.run_reached
    assert without.stats.run_steers == 0
    assert with_run.stats.vertices == without.stats.vertices
    assert with_run.trajectory is not None and without.trajectory is not None
    assert np.array_equal(with_run.trajectory.states, without.trajectory.states)
