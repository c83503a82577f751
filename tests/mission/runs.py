"""Missions and plans shared by the mission tests, each flown or planned once per session
(a nominal run is the baseline of its disturbed twin)."""

from __future__ import annotations

import math
from functools import cache
from typing import Any

from rksp.mission.flight import MissionResult, fly_mission
from rksp.mission.interface import InitialPlan, InProcessPlanner
from rksp.mission.world import Disturbances
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario


def problem_of(raw: dict[str, Any]) -> PlanningProblem:
    """The planning problem of a scenario (it must be valid)."""
    problem = build_problem(raw)
    assert isinstance(problem, PlanningProblem), problem
    return problem


@cache
def builtin(name: str) -> tuple[dict[str, Any], PlanningProblem]:
    """A built-in scenario's JSON and problem (do not mutate the JSON: copy it)."""
    raw = builtin_scenario(name)
    return raw, problem_of(raw)


@cache
def initial_plan(name: str, seed: int, refine: bool = True) -> InitialPlan:
    """The initial plan of a built-in scenario."""
    _, problem = builtin(name)
    plan = InProcessPlanner(problem, refine=refine).plan(seed)
    assert isinstance(plan, InitialPlan), plan
    return plan


@cache
def flown(name: str, seed: int, refine: bool = True,
          disturbances: Disturbances | None = None,
          fallback_limit_s: float = math.inf) -> MissionResult:
    """The mission of a built-in scenario, with the in-process planner (refinement of
    the initial plan ``refine``)."""
    _, problem = builtin(name)
    return fly_mission(problem, InProcessPlanner(problem, refine=refine), seed,
                       disturbances=disturbances, fallback_limit_s=fallback_limit_s)
