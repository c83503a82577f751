"""The pipeline: one deadline through RKP, pruning and refinement; typed, same-shaped stats."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.planner.core.deadline import Deadline, clock
from rksp.planner.core.outcome import PlanStatus, RefineStatus
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.npo.refine import Refinement, RefineStats
from rksp.planner.pipeline import PlanResult, _flyable_choice, plan
from rksp.planner.rkp.planner import RKPSettings

SETTINGS = RKPSettings(seed=1)
SHARED_KEYS = {"status", "refinement", "message", "trajectory", "waypoints", "stats"}


@pytest.fixture(scope="module")
def problem() -> PlanningProblem:
    built = build_problem(builtin_scenario("open-water"))
    assert isinstance(built, PlanningProblem)
    return built


@pytest.fixture(scope="module")
def refined(problem: PlanningProblem, sim: ClosedLoopSimulator) -> PlanResult:
    result = plan(problem, SETTINGS, Deadline.after(30.0), sim=sim)
    assert result.refinement is RefineStatus.REFINED
    return result


def assert_same_keys(a: dict[str, Any], b: dict[str, Any], where: str = "stats") -> None:
    """The same keys at every level where both sides have an object."""
    assert set(a) == set(b), where
    for key in a:
        if isinstance(a[key], dict) and isinstance(b[key], dict):
            assert_same_keys(a[key], b[key], f"{where}.{key}")


def assert_shared_format(result: PlanResult, refined: PlanResult) -> dict[str, Any]:
    payload = json.loads(json.dumps(result.to_json()))
    assert set(payload) == SHARED_KEYS
    assert payload["status"] == result.status.value
    assert payload["refinement"] == result.refinement.value
    assert_same_keys(payload["stats"], refined.to_json()["stats"])
    assert_same_keys(payload["stats"]["refinement"], refined.to_json()["stats"]["refinement"])
    return payload


def test_no_refinement_gives_rkp_path_with_the_stats_of_a_refined_call(
        problem: PlanningProblem, sim: ClosedLoopSimulator, refined: PlanResult) -> None:
    result = plan(problem, SETTINGS, Deadline.after(30.0), refine=False, sim=sim)
    assert result.status is PlanStatus.EXACT
    assert result.refinement is result.stats.refinement.status is RefineStatus.NOT_REQUESTED
    stats = result.stats
    assert stats.pruning is None and stats.pruned is None and stats.refined is None
    assert stats.timings.prune_s is None and stats.timings.solve_s is None
    assert stats.rkp_path is not None and stats.rkp_path == refined.stats.rkp_path  # same seed
    assert stats.duration_s == stats.rkp_path.duration_s
    assert stats.waypoints == stats.rkp_path.waypoints
    payload = assert_shared_format(result, refined)
    assert payload["stats"]["refinement"]["status"] == "NOT_REQUESTED"
    assert result.trajectory is not None
    assert len(payload["trajectory"]) == len(result.trajectory.t)


def test_a_refinement_deadline_already_passed_falls_back_to_the_pruned_path(
        problem: PlanningProblem, sim: ClosedLoopSimulator, refined: PlanResult) -> None:
    result = plan(problem, SETTINGS, Deadline.after(30.0), sim=sim, refine_budget=0.0)
    assert result.status is PlanStatus.EXACT
    assert result.refinement is RefineStatus.OUT_OF_TIME
    ref = result.stats.refinement
    assert ref.reason == "the deadline passed before the solver build"
    assert ref.ipopt_return is None and ref.nodes is None and ref.certificate is None
    assert result.stats.pruned == refined.stats.pruned   # the same pruned path, flown
    assert result.stats.duration_s == result.stats.pruned.duration_s
    assert result.stats.refined is None
    assert result.stats.pruning is not None and not result.stats.pruning.cut_short
    assert_shared_format(result, refined)


def test_an_expired_deadline_is_an_outcome_not_an_exception(
        problem: PlanningProblem, sim: ClosedLoopSimulator, refined: PlanResult) -> None:
    result = plan(problem, SETTINGS, Deadline(clock()), sim=sim)
    assert not result.status.is_success
    assert result.refinement is RefineStatus.NO_PATH
    assert result.stats.refinement.reason.startswith("no exact path")
    assert result.stats.pruning is None and result.stats.refined is None
    assert_shared_format(result, refined)


def test_a_short_deadline_returns_a_valid_fallback(
        problem: PlanningProblem, sim: ClosedLoopSimulator, refined: PlanResult) -> None:
    # enough for RKP on a quiet machine, not for pruning and refinement
    budget = 2.0 * refined.stats.rkp.planning_time_s + 0.05
    result = plan(problem, SETTINGS, Deadline.after(budget), sim=sim)
    assert_shared_format(result, refined)
    if not result.status.is_success:   # a loaded machine: RKP itself ran out
        assert result.refinement is RefineStatus.NO_PATH
        return
    assert result.refinement in (RefineStatus.OUT_OF_TIME, RefineStatus.REFINED)
    if result.refinement is RefineStatus.OUT_OF_TIME:
        assert result.stats.pruned is not None and result.stats.refined is None
        assert result.stats.duration_s == result.stats.pruned.duration_s
        assert result.stats.refinement.reason.startswith("the deadline")


def test_refined_waypoints_are_where_and_when_the_refined_plan_passes(
        refined: PlanResult) -> None:
    traj, waypoints = refined.trajectory, refined.waypoints
    assert traj is not None and waypoints is not None
    assert len(waypoints.positions) == refined.stats.pruned.waypoints  # type: ignore[union-attr]
    assert waypoints.times[0] == 0.0
    assert (np.diff(waypoints.times) > 0).all() and waypoints.times[-1] <= traj.t[-1]
    for position, yaw, t in zip(waypoints.positions, waypoints.headings, waypoints.times,
                                strict=True):
        k = int(np.searchsorted(traj.t, t))
        assert traj.t[k] == t
        assert np.array_equal(traj.states[k, :3], position) and traj.states[k, 5] == yaw


def test_a_refined_plan_that_breaks_a_limit_the_unrefined_keeps_is_not_flown(
        problem: PlanningProblem, sim: ClosedLoopSimulator) -> None:
    unrefined = plan(problem, SETTINGS, Deadline.after(30.0), refine=False, sim=sim)
    path, waypoints = unrefined.trajectory, unrefined.waypoints
    assert path is not None and waypoints is not None
    broken = path.controls.copy()
    broken[50:, 2] = np.minimum(broken[50:, 2] + 8.0, 20.0)     # an 8 N thrust step
    bad = Trajectory(path.t, path.states, broken)
    offered = Refinement(RefineStatus.REFINED, bad, RefineStats(RefineStatus.REFINED))
    chosen, _, refinement, report = _flyable_choice(problem, path, waypoints, offered)
    assert chosen is path and report is not None and report.passed
    assert refinement.status is RefineStatus.CERTIFICATE_FAILED
    assert refinement.stats.reason.startswith("the refined plan is not flyable: thrust slew")
    # when neither is flyable the refined one stays, and its report says why
    both_bad = Trajectory(path.t, path.states, broken.copy())
    chosen, _, refinement, report = _flyable_choice(problem, both_bad, waypoints, offered)
    assert chosen is bad and refinement is offered
    assert report is not None and not report.passed


@pytest.mark.parametrize("budget", [0.5, 2.0, 10.0])
def test_the_budget_covers_the_whole_call(budget: float, sim: ClosedLoopSimulator) -> None:
    """RKP, pruning, the solver build, IPOPT and the checks all end by one deadline; the
    stated margin (1 s, or 20 % of a longer budget) covers the granularity of a stage's
    last step (a shortcut flown, an IPOPT iteration, the flyability check; at 10 s the
    maze's solver build, ~1.5-3 s, is not interruptible) on this noisy machine."""
    margin = max(1.0, 0.2 * budget)
    maze = build_problem(builtin_scenario("maze-like"))
    assert isinstance(maze, PlanningProblem)
    started = clock()
    result = plan(maze, SETTINGS, Deadline.after(budget), sim=sim)
    elapsed = clock() - started
    assert elapsed <= budget + margin, (elapsed, result.stats.timings)
    if budget <= 2.0:
        assert result.refinement is not RefineStatus.REFINED   # a maze is not refined in 2 s
    assert result.stats.timings.total_s <= budget + margin


def test_the_first_path_is_handed_on_before_the_refinement(
        problem: PlanningProblem, sim: ClosedLoopSimulator, refined: PlanResult) -> None:
    first: list[PlanResult] = []
    result = plan(problem, SETTINGS, Deadline.after(30.0), sim=sim, on_first_path=first.append)
    assert len(first) == 1
    early = first[0]
    assert early.status is PlanStatus.EXACT
    assert early.refinement is RefineStatus.NOT_REQUESTED
    assert early.trajectory is not None and early.stats.flyability is not None
    assert early.stats.flyability.passed
    assert_shared_format(early, refined)
    # the same RKP path the final plan was refined from
    assert early.stats.rkp_path == result.stats.rkp_path
    assert result.refinement is RefineStatus.REFINED
