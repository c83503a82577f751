"""Missions under harder conditions, with the real planner and solver, checked
independently against the truth (:mod:`tests.mission.truth`).

- dynamic-type missions with refinement on: moving spheres timed for the refined
  initial plan itself (the public ``dynamic`` scenario's are timed for cruise speed);
- noisy moving-obstacle reports and an obstacle that turns, after its first sighting,
  onto a collision course with the plan (``dynamic``, unrefined plans: the speed its
  obstacles are timed for);
- model mismatch: a plant with 10 % more drag than the planner's model
  (``unknown-static``, refined plans).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest

from rksp.mission.flight import SENSE_PERIOD, MissionResult, MissionStatus, fly_mission
from rksp.mission.interface import InitialPlan, InProcessPlanner
from rksp.mission.sonar import sensed
from rksp.mission.world import Disturbances, VelocityChange, executed_flyability
from rksp.planner.core.outcome import ReplanStatus
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.trajectory import Trajectory
from tests.mission.runs import builtin, flown, initial_plan, problem_of
from tests.mission.truth import assert_arrived, assert_clear, moving_gaps

#: where along the refined plan (share of its duration) a sphere meets it, and how
CROSSINGS = ((0.35, "across"), (0.65, "head-on"))
SPHERE_RADIUS_M = 3.0
SPHERE_SPEED_M_S = 0.8

#: the turning obstacle: s after its first sighting, s from the turn to the plan
TURN_DELAY_S = 15.0
INTERCEPT_S = 30.0
REPORT_NOISE_M = 1.5

DRAG_FACTOR = 1.1

#: s of fallbacks only after which a mission stops short (STALLED, saying why)
FALLBACK_LIMIT_S = 15.0


def _assert_flyable(mission: MissionResult) -> None:
    report = mission.stats.flyability
    assert report is not None and report.passed, report.reason if report else None


# --- dynamic-type missions timed for the refined plan -------------------------------


def _timed_for(raw: dict[str, Any], plan: Trajectory) -> dict[str, Any]:
    """``raw`` with its moving obstacles replaced by spheres that meet ``plan``: one at
    each of ``CROSSINGS``, on a straight track through the plan's position at that
    moment, across it from the left or head-on along the plan's heading."""
    timed = copy.deepcopy(raw)
    timed["moving_obstacles"] = []
    for k, (share, course) in enumerate(CROSSINGS):
        i = int(np.searchsorted(plan.t, plan.t[0] + share * plan.duration))
        psi = plan.states[i, 5]
        ahead, left = np.array([np.cos(psi), np.sin(psi), 0.0]), np.array(
            [-np.sin(psi), np.cos(psi), 0.0])
        velocity = SPHERE_SPEED_M_S * (left if course == "across" else -ahead)
        timed["moving_obstacles"].append({
            "id": f"x{k + 1}", "type": "sphere", "radius": SPHERE_RADIUS_M,
            "center": (plan.states[i, :3] - velocity * plan.t[i]).tolist(),
            "velocity": velocity.tolist()})
    return timed


class _Planned(InProcessPlanner):
    """The in-process planner (defaults: refinement on) with its initial plan made
    already: the plan the spheres were timed for.  It is the plan the planner makes
    for the timed scenario too (an initial plan sees only the known static obstacles,
    which the timed scenario shares with ``dynamic``; checked below), made once."""

    def __init__(self, problem: PlanningProblem, initial: InitialPlan) -> None:
        super().__init__(problem)
        self.initial = initial

    def plan(self, seed: int) -> InitialPlan:
        return self.initial


def test_the_initial_plan_does_not_see_the_moving_spheres() -> None:
    raw, _ = builtin("dynamic")
    initial = initial_plan("dynamic", 0)
    timed = problem_of(_timed_for(raw, initial.trajectory))
    again = InProcessPlanner(timed).plan(0)
    assert isinstance(again, InitialPlan)
    assert np.array_equal(again.trajectory.states, initial.trajectory.states)
    assert np.array_equal(again.trajectory.controls, initial.trajectory.controls)


# seeds 2-4 are the benchmark-style repeats: ``pytest -m slow`` runs them
@pytest.mark.parametrize("seed", [0, 1, *(pytest.param(s, marks=pytest.mark.slow)
                                          for s in (2, 3, 4))])
def test_refined_dynamic_missions_avoid_spheres_timed_for_their_plan(seed: int) -> None:
    raw, _ = builtin("dynamic")
    initial = initial_plan("dynamic", seed)
    plan = initial.trajectory
    timed = _timed_for(raw, plan)
    # each sphere meets the refined plan, unrepaired
    for ob in timed["moving_obstacles"]:
        assert moving_gaps(ob, plan.t, plan.states[:, :3]).min() < 0.0, ob["id"]
    problem = problem_of(timed)
    mission = fly_mission(problem, _Planned(problem, initial), seed,
                          fallback_limit_s=FALLBACK_LIMIT_S)
    assert mission.status is MissionStatus.REACHED, mission.stats
    assert_arrived(timed, mission.states)
    assert_clear(timed, mission.t, mission.states)
    _assert_flyable(mission)
    # each sphere is seen before it comes near, and LRK repairs the plan around them
    for ob in timed["moving_obstacles"]:
        nearest = mission.t[np.argmin(moving_gaps(ob, mission.t, mission.states[:, :3]))]
        assert mission.first_seen[ob["id"]] < nearest - 10.0, ob["id"]
    repaired = [r for r in mission.replans
                if "moving obstacle" in r.trigger and r.status is ReplanStatus.REPLANNED]
    assert repaired, [(r.t, r.trigger, r.status) for r in mission.replans]


# --- noisy reports and a turn onto a collision course ---------------------------------


def _first_sighting(problem: PlanningProblem, plan: Trajectory) -> tuple[str, float]:
    """The moving obstacle a vehicle on ``plan`` sees first, and when (s)."""
    sc = problem.scenario
    for t in np.arange(0.0, plan.t[-1], SENSE_PERIOD):
        x = plan.states[int(np.searchsorted(plan.t, t + 1e-9, side="right")) - 1]
        for ob in sc.moving_obstacles:
            if sensed(ob.moved(float(t)), x[:3], x[5], sc.sensor_range, sc.sensor_fov):
                return ob.id, float(t)
    raise AssertionError("no moving obstacle is seen along the plan")


def _collision_course(problem: PlanningProblem, plan: Trajectory) -> VelocityChange:
    """The first obstacle seen along ``plan`` turns, ``TURN_DELAY_S`` after it is seen,
    onto a straight course to where the plan is ``INTERCEPT_S`` after the turn."""
    ident, seen = _first_sighting(problem, plan)
    ob = next(o for o in problem.scenario.moving_obstacles if o.id == ident)
    turn = seen + TURN_DELAY_S
    target = plan.states[int(np.searchsorted(plan.t, turn + INTERCEPT_S)), :3]
    velocity = (target - (ob.center + ob.velocity * turn)) / INTERCEPT_S
    return VelocityChange(ident, TURN_DELAY_S, (velocity[0], velocity[1], velocity[2]))


def _noisy(seed: int) -> tuple[Disturbances, MissionResult]:
    _, problem = builtin("dynamic")
    change = _collision_course(problem, initial_plan("dynamic", seed, refine=False).trajectory)
    disturbances = Disturbances(report_noise_m=REPORT_NOISE_M, velocity_change=change,
                                seed=seed)
    return disturbances, flown("dynamic", seed, refine=False, disturbances=disturbances,
                               fallback_limit_s=FALLBACK_LIMIT_S)


@pytest.mark.parametrize("seed", [0, 1])
def test_dynamic_missions_with_noisy_reports_and_a_turning_obstacle(seed: int) -> None:
    raw, _ = builtin("dynamic")
    disturbances, mission = _noisy(seed)
    change = disturbances.velocity_change
    assert change is not None
    turned = mission.first_seen[change.obstacle_id] + change.delay_s
    assert turned < mission.t[-1]                  # it turned during the mission
    assert mission.status is MissionStatus.REACHED, mission.stats
    assert_arrived(raw, mission.states)
    assert_clear(raw, mission.t, mission.states,
                 {change.obstacle_id: (turned, change.velocity_m_s)})
    _assert_flyable(mission)


# --- model mismatch: a plant with 10 % more drag ---------------------------------------


def _drag_ratio(problem: PlanningProblem, mission: MissionResult) -> float:
    """Applied thrust over the planner's model's surge drag at the flown speed, summed
    over the flight (1 for a plant with the model's drag)."""
    u = mission.states[:-1, 6]
    return float(mission.controls[:, 2].sum() / (-problem.vehicle.Xuu * u * np.abs(u)).sum())


# refinement brings seeds 0-3 to one plan of unknown-static: 0 and 4 fly two missions
@pytest.mark.parametrize("seed", [0, pytest.param(4, marks=pytest.mark.slow)])
def test_missions_with_more_drag_than_the_model_avoid_the_hidden_obstacles(seed: int
                                                                          ) -> None:
    raw, problem = builtin("unknown-static")
    mission = flown("unknown-static", seed,
                    disturbances=Disturbances(plant_drag_factor=DRAG_FACTOR),
                    fallback_limit_s=FALLBACK_LIMIT_S)
    assert mission.status is MissionStatus.REACHED, mission.stats
    assert_arrived(raw, mission.states)
    assert_clear(raw, mission.t, mission.states)
    assert any("unknown obstacle" in r.trigger for r in mission.replans)
    _assert_flyable(mission)
    # the mismatch is real: 10 % more thrust than the model needs at the flown speed
    # (the nominal plant's thrust matches its model), and the flight is no solution of
    # the planner's model
    nominal = flown("unknown-static", seed)
    assert _drag_ratio(problem, nominal) == pytest.approx(1.0, abs=0.01)
    assert _drag_ratio(problem, mission) == pytest.approx(DRAG_FACTOR, abs=0.015)
    as_planned = executed_flyability(problem, mission.t, mission.states, mission.controls)
    assert as_planned is not None and "dynamics_linear_velocity" in as_planned.failed
    # the plant lags its plans: it flies on past the last plan's end, briefly
    assert mission.stats.run_out_s < 1.0
