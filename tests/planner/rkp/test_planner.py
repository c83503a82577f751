"""RKP end to end: public scenarios pass the independent check, determinism, statuses,
the grid index."""

from __future__ import annotations

import numpy as np
import pytest

from rksp.planner.core.deadline import Deadline
from rksp.planner.core.outcome import PlanStatus
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario
from rksp.planner.core.trajectory import json_value
from rksp.planner.rkp.planner import RKPlanner, RKPSettings, StopReason
from rksp.planner.rkp.tree import GridIndex
from tests.trajectory_check import check_trajectory


def load(name: str) -> dict:
    return builtin_scenario(name)


def problem_of(raw: dict) -> PlanningProblem:
    problem = build_problem(raw)
    assert isinstance(problem, PlanningProblem), problem
    return problem


@pytest.mark.parametrize("name", ["open-water", "narrow-passage", "maze-like",
                                  "unknown-static", "dynamic"])
def test_public_scenario_plans_pass_independent_check(name: str) -> None:
    raw = load(name)
    result = RKPlanner(problem_of(raw), RKPSettings(seed=0)).solve(Deadline.after(120.0))
    assert result.status is PlanStatus.EXACT, result.message
    payload = json_value(result)
    assert "tree_edges" not in payload
    assert check_trajectory(payload["trajectory"], raw) == []
    stats = payload["stats"]
    assert stats["termination"] == "GOAL_REACHED"
    assert stats["vertices"] >= len(payload["waypoints"]) >= 2
    assert stats["path"]["waypoints"] == len(payload["waypoints"])
    assert stats["path"]["length_m"] > np.linalg.norm(
        np.subtract(raw["goal"]["position"], raw["start"]["position"])) - 2 * raw["goal"]["radius"]
    assert stats["path"]["duration_s"] == pytest.approx(payload["trajectory"][-1]["t"])
    first, last = payload["waypoints"][0], payload["waypoints"][-1]
    assert first["position"] == raw["start"]["position"]
    assert np.linalg.norm(np.subtract(last["position"], raw["goal"]["position"])) <= 10.0


def test_same_seed_same_tree_and_path() -> None:
    problem = problem_of(load("open-water"))
    # the tree itself (in open water the run along the guide, which draws no random
    # number, would reach the goal first: tests/planner/rkp/test_run.py)
    a = RKPlanner(problem, RKPSettings(seed=7, guide_run=False)).solve(Deadline.after(30.0))
    b = RKPlanner(problem, RKPSettings(seed=7, guide_run=False)).solve(Deadline.after(30.0))
    c = RKPlanner(problem, RKPSettings(seed=8, guide_run=False)).solve(Deadline.after(30.0))
    assert a.stats.vertices == b.stats.vertices
    assert a.trajectory is not None and b.trajectory is not None and c.trajectory is not None
    assert np.array_equal(a.trajectory.states, b.trajectory.states)
    assert len(a.tree_edges) == len(b.tree_edges)
    assert all(np.array_equal(x, y) for x, y in zip(a.tree_edges, b.tree_edges, strict=True))
    assert not np.array_equal(a.trajectory.states[-1], c.trajectory.states[-1])


def test_iteration_cap_gives_approximate_never_success() -> None:
    result = RKPlanner(problem_of(load("maze-like")), RKPSettings(max_iterations=5)).solve(
        Deadline.after(30.0))
    assert result.status is PlanStatus.APPROXIMATE
    assert not result.status.is_success
    assert "closest approach" in result.message
    assert result.stats.termination is StopReason.ITERATION_CAP
    assert result.stats.iterations == 5
    assert result.stats.best_distance_to_goal_m > 10.0


def test_passed_deadline_stops_the_tree_before_it_grows() -> None:
    result = RKPlanner(problem_of(load("maze-like"))).solve(Deadline(at=0.0))
    assert result.status is PlanStatus.TIMEOUT
    assert result.stats.termination is StopReason.TIME_BUDGET
    assert result.stats.iterations == 0 and result.stats.vertices == 1
    assert result.trajectory is None and result.stats.path is None


def test_timeout_when_no_edge_can_grow() -> None:
    raw = load("open-water")
    raw.update(bounds={"min": [0, 0, 0], "max": [6, 6, 6]}, obstacles=[])
    raw["start"]["position"] = [3, 3, 3]
    raw["goal"] = {"position": [4.5, 3, 3], "radius": 0.5}
    result = RKPlanner(problem_of(raw), RKPSettings(max_iterations=20)).solve(
        Deadline.after(30.0))
    assert result.status is PlanStatus.TIMEOUT
    assert result.trajectory is None


def test_grid_index_matches_brute_force() -> None:
    rng = np.random.default_rng(11)
    index = GridIndex(30.0)
    points = rng.uniform([0, 0, 0], [1000, 1000, 100], (2000, 3))
    for p in points:
        index.add(p)
    for _ in range(100):
        query = rng.uniform([-200, -200, -50], [1200, 1200, 150])
        expected = np.argsort(np.linalg.norm(points - query, axis=1))[:8]
        assert list(index.near(query, 8)) == list(expected)


def test_a_vertex_near_the_goal_is_flown_at_it_edge_after_edge() -> None:
    """With the whole map inside ``goal_connect``, each new vertex steers at the goal and
    so does each edge's end while it comes nearer (up to ``goal_chain`` edges): iterations
    grow several vertices at once, and open water takes well under half the iterations
    it takes without (seeds 0-4, unguided); the paths pass the independent check."""
    raw = load("open-water")
    problem = problem_of(raw)
    counts = {}
    for connect, chain in ((1e4, 40), (0.0, 1)):
        counts[connect] = 0
        for seed in range(5):
            result = RKPlanner(problem, RKPSettings(seed=seed, goal_connect=connect,
                                                    goal_chain=chain, guide_bias=0.0)
                               ).solve(Deadline.after(30.0))
            assert result.status is PlanStatus.EXACT, result.message
            assert check_trajectory(json_value(result)["trajectory"], raw) == []
            counts[connect] += result.stats.iterations
            if connect:
                assert result.stats.vertices > result.stats.iterations + 1
    assert counts[1e4] < 0.5 * counts[0.0], counts
