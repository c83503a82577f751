"""Missions for Table 2: plan, fly, sense and re-plan, as the seed's scenarios 2 and 3 do.

The seed's Table 2 counts the local paths re-planned around what the vehicle finds on
the way.  Those counts come from flying the mission: :func:`rksp.mission.flight.fly_mission`
with the in-process planner (RKP + NPO for the initial plan within the budget plus the
refinement budget, LRK within 2 s per re-plan), on the scenarios with hidden or moving
obstacles (``unknown-static``, ``dynamic``); the two static scenarios have nothing to
re-plan around.  As in ``bench.lrk``, ``dynamic``'s initial plan is not refined: its
moving obstacles are timed for the cruise speed along the unrefined path.
"""

from __future__ import annotations

from typing import Any

from bench.harness.planners import path_points
from bench.harness.records import Record
from rksp.mission.flight import MissionStatus, fly_mission
from rksp.mission.interface import InProcessPlanner
from rksp.planner.core.problem import PlanningProblem

MISSION = "RKSP mission"
#: scenarios whose missions re-plan, and whether their initial plan is refined
MISSION_SCENARIOS = {"unknown-static": True, "dynamic": False}
REPLAN_BUDGET_S = 2.0


def run_mission(problem: PlanningProblem, seed: int, budget_s: float, refine_budget_s: float,
                base: dict[str, Any]) -> Record:
    """One mission of ``problem`` (module docstring) as a record: ``verified`` when it
    reached the goal and its executed flight passed the flyability check against the
    true world (hidden obstacles, moving ones on their tracks)."""
    refine = MISSION_SCENARIOS.get(problem.scenario.name, True)
    planner = InProcessPlanner(problem, replan_budget=REPLAN_BUDGET_S, refine=refine,
                               plan_budget=budget_s + refine_budget_s)
    mission = fly_mission(problem, planner, seed)
    stats = mission.stats
    reached = mission.status is MissionStatus.REACHED
    flyable = stats.flyability is not None and stats.flyability.passed
    reason = None
    if not reached:
        reason = f"{mission.status.value}: {stats.reason}"
    elif not flyable:
        reason = stats.flyability.reason if stats.flyability else "no flyability report"
    return Record(**base, planner=MISSION, implementation="rksp",
                  model="our closed-loop 6-DOF vehicle, LQR tracking", solved=reached,
                  verified=reached and flyable, length_m=round(stats.path_cost_m, 3),
                  duration_s=round(stats.duration_s, 3), vertices=stats.offspring_vertices,
                  replanned_local_paths=stats.replanned_local_paths,
                  initial_length_m=stats.initial_path_length_m, reason=reason,
                  path=path_points(mission.states[:, :3]))
