"""Closed-loop missions with hidden and moving obstacles, checked independently."""

from __future__ import annotations

import numpy as np
import pytest

from rksp.mission.flight import MissionStatus, fly_mission
from rksp.mission.interface import InProcessPlanner
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario
from tests.trajectory_check import signed_distance


def _problem(name: str) -> tuple[dict, PlanningProblem]:
    raw = builtin_scenario(name)
    problem = build_problem(raw)
    assert isinstance(problem, PlanningProblem)
    return raw, problem


def _assert_safe_and_arrived(raw: dict, t: np.ndarray, states: np.ndarray) -> None:
    positions = states[:, :3]
    goal = raw["goal"]
    assert np.linalg.norm(positions[-1] - goal["position"]) <= goal["radius"]
    clearance = raw["clearance"]
    for ob in raw["obstacles"] + raw["unknown_obstacles"]:
        assert signed_distance(positions, ob).min() >= clearance - 1e-6, ob["id"]
    for ob in raw["moving_obstacles"]:
        centres = np.asarray(ob["center"]) + np.outer(t, ob["velocity"])
        gaps = [signed_distance(positions[i:i + 1], dict(ob, center=centres[i].tolist()))[0]
                for i in range(len(t))]
        assert min(gaps) >= clearance, ob["id"]


@pytest.mark.parametrize("seed", range(5))
def test_unknown_static_missions_avoid_the_hidden_obstacles(seed: int) -> None:
    raw, problem = _problem("unknown-static")
    mission = fly_mission(problem, InProcessPlanner(problem), seed)
    assert mission.status is MissionStatus.REACHED, mission.stats
    _assert_safe_and_arrived(raw, mission.t, mission.states)
    detected = {r.trigger for r in mission.replans}
    assert any("unknown obstacle" in trigger for trigger in detected)
    assert mission.stats.replanned_local_paths >= 1
    assert mission.stats.reason is None
    # the executed flight keeps every flight limit (checked against the true world)
    assert mission.stats.flyability is not None and mission.stats.flyability.passed, (
        mission.stats.flyability.reason if mission.stats.flyability else None)
    assert mission.stats.duration_s == pytest.approx(mission.t[-1], abs=1e-3)


@pytest.mark.parametrize("seed", range(5))
def test_dynamic_missions_avoid_the_moving_obstacles(seed: int) -> None:
    raw, problem = _problem("dynamic")
    # unrefined plans fly at cruise speed, the speed the moving obstacles are timed for
    mission = fly_mission(problem, InProcessPlanner(problem, refine=False), seed)
    assert mission.status is MissionStatus.REACHED, mission.stats
    _assert_safe_and_arrived(raw, mission.t, mission.states)
    assert any("moving obstacle" in r.trigger for r in mission.replans)
    assert mission.stats.flyability is not None and mission.stats.flyability.passed, (
        mission.stats.flyability.reason if mission.stats.flyability else None)


def test_a_mission_without_an_initial_plan_says_why() -> None:
    _, problem = _problem("maze-like")
    # 50 ms cannot reach the goal of the maze: the planner answers APPROXIMATE
    mission = fly_mission(problem, InProcessPlanner(problem, plan_budget=0.05), 0)
    assert mission.status is MissionStatus.PLAN_FAILED
    assert mission.stats.reason is not None and "goal not reached" in mission.stats.reason
    payload = mission.to_json()
    assert payload["status"] == "PLAN_FAILED" and payload["executed"] == []
    assert payload["stats"]["reason"] == mission.stats.reason
