"""A mission in a current: a hidden obstacle inside the river band, re-planned around by
LRK in the same current the plant flies."""

from __future__ import annotations

import copy

import numpy as np

from rksp.mission.flight import MissionStatus, fly_mission
from rksp.mission.interface import InitialPlan, InProcessPlanner
from rksp.planner.core.scenario import builtin_scenario
from tests.mission.runs import problem_of
from tests.mission.truth import assert_arrived, assert_clear


def test_a_mission_across_the_river_avoids_a_hidden_obstacle_in_the_band() -> None:
    raw = copy.deepcopy(builtin_scenario("river-crossing"))
    raw["moving_obstacles"] = []
    # the plan flies RKP's path (unrefined: deterministic for its seed whatever the load);
    # the wreck lies on it, in the band, so the mission must re-plan around it
    initial = InProcessPlanner(problem_of(raw), refine=False).plan(0)
    assert isinstance(initial, InitialPlan)
    path = initial.trajectory.states[:, :3]
    on_path = path[int(np.argmin(np.abs(path[:, 0] - 250.0)))]
    raw["unknown_obstacles"] = [{"id": "wreck", "type": "sphere",
                                 "center": on_path.tolist(), "radius": 8.0}]
    problem = problem_of(raw)
    # a 5 s re-planning budget: the repair, not the machine's load, is under test
    planner = InProcessPlanner(problem, replan_budget=5.0, refine=False)
    mission = fly_mission(problem, planner, 0)
    assert mission.status is MissionStatus.REACHED, mission.stats
    assert_arrived(raw, mission.states)
    assert_clear(raw, mission.t, mission.states)
    assert any("unknown obstacle" in r.trigger for r in mission.replans)
    assert mission.stats.replanned_local_paths >= 1
    report = mission.stats.flyability
    assert report is not None and report.passed, report.reason if report else None
    # the executed samples carry the velocity through the water: the current in the band
    samples = mission.to_json()["executed"]
    north = np.array([s["position"][0] for s in samples])
    ground = np.array([s["velocity"] for s in samples])
    water = np.array([s["velocity_water"] for s in samples])
    band = (north > 210.0) & (north < 290.0)
    np.testing.assert_allclose(np.linalg.norm(ground[band] - water[band], axis=1), 0.5,
                               atol=1e-6)
