"""Closed-loop missions with hidden and moving obstacles, checked independently."""

from __future__ import annotations

import pytest

from rksp.mission.flight import MissionStatus, fly_mission
from rksp.mission.interface import InProcessPlanner
from tests.mission.runs import builtin, flown
from tests.mission.truth import assert_arrived, assert_clear


# seeds 2-4 are the benchmark-style repeats: ``pytest -m slow`` runs them
@pytest.mark.parametrize("seed", [0, 1, *(pytest.param(s, marks=pytest.mark.slow)
                                          for s in (2, 3, 4))])
def test_unknown_static_missions_avoid_the_hidden_obstacles(seed: int) -> None:
    raw, _ = builtin("unknown-static")
    mission = flown("unknown-static", seed)
    assert mission.status is MissionStatus.REACHED, mission.stats
    assert_arrived(raw, mission.states)
    assert_clear(raw, mission.t, mission.states)
    detected = {r.trigger for r in mission.replans}
    assert any("unknown obstacle" in trigger for trigger in detected)
    assert mission.stats.replanned_local_paths >= 1
    assert mission.stats.reason is None
    # the executed flight keeps every flight limit (checked against the true world)
    assert mission.stats.flyability is not None and mission.stats.flyability.passed, (
        mission.stats.flyability.reason if mission.stats.flyability else None)
    assert mission.stats.duration_s == pytest.approx(mission.t[-1], abs=1e-3)
    assert mission.stats.run_out_s == 0.0     # the plant is the planner's model


@pytest.mark.parametrize("seed", range(5))
def test_dynamic_missions_avoid_the_moving_obstacles(seed: int) -> None:
    raw, _ = builtin("dynamic")
    # unrefined plans fly at cruise speed, the speed the moving obstacles are timed for
    mission = flown("dynamic", seed, refine=False)
    assert mission.status is MissionStatus.REACHED, mission.stats
    assert_arrived(raw, mission.states)
    assert_clear(raw, mission.t, mission.states)
    assert any("moving obstacle" in r.trigger for r in mission.replans)
    assert mission.stats.flyability is not None and mission.stats.flyability.passed, (
        mission.stats.flyability.reason if mission.stats.flyability else None)


def test_a_mission_without_an_initial_plan_says_why() -> None:
    _, problem = builtin("maze-like")
    # 50 ms cannot reach the goal of the maze: the planner answers APPROXIMATE (or, when
    # the guide's grid search took most of it, TIMEOUT with no edge grown); either way the
    # mission says so in the planner's words
    mission = fly_mission(problem, InProcessPlanner(problem, plan_budget=0.05), 0)
    assert mission.status is MissionStatus.PLAN_FAILED
    reason = mission.stats.reason
    assert reason is not None
    assert reason.startswith("goal not reached") or reason.startswith(
        "no edge could be grown from the start"), reason
    payload = mission.to_json()
    assert payload["status"] == "PLAN_FAILED" and payload["executed"] == []
    assert payload["stats"]["reason"] == mission.stats.reason
