"""The objectives (cruise, min_time, min_energy): speed held, energy ordered, energy figure
checked against an independent integration of the returned samples."""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np
import pytest

from rksp.planner.core.deadline import Deadline
from rksp.planner.core.objective import (
    SETTLED_AFTER_S,
    Objective,
    ObjectiveKind,
    parse_objective,
)
from rksp.planner.core.outcome import PlanStatus, RefineStatus, Rejection
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario, parse_obstacle
from rksp.planner.lrk.replanner import Replanner
from rksp.planner.lrk.update import ObstacleUpdate
from rksp.planner.pipeline import PlanResult, plan
from rksp.planner.rkp.planner import RKPSettings

SCENARIO = "open-water"
HOTEL_W = 25.0


def _problem(objective: Objective) -> PlanningProblem:
    problem = build_problem(builtin_scenario(SCENARIO), objective)
    assert isinstance(problem, PlanningProblem), problem
    return problem


@lru_cache(maxsize=8)
def planned(kind: str, speed: float | None = None, arrive_by: float | None = None) -> PlanResult:
    objective = parse_objective(kind, speed, arrive_by)
    assert isinstance(objective, Objective)
    result = plan(_problem(objective), RKPSettings(seed=1), Deadline.after(120.0))
    assert result.status is PlanStatus.EXACT
    assert result.refinement is RefineStatus.REFINED, result.stats.refinement.reason
    assert result.stats.flyability is not None and result.stats.flyability.passed
    return result


def _independent_energy(samples: list[dict[str, Any]], hotel_w: float) -> float:
    """Trapezoidal integral of thrust x surge through the water over the JSON samples,
    plus the hotel load: written apart from rksp.planner.core.energy."""
    t = np.array([s["t"] for s in samples])
    power = np.array([s["controls"]["thrust"] * s["velocity_water"][0] for s in samples])
    return float(np.trapezoid(power, t) + hotel_w * (t[-1] - t[0]))


@pytest.mark.parametrize("speed", [1.3, None, 1.8])
def test_cruise_holds_the_requested_speed_within_2_percent_after_the_transient(
        speed: float | None) -> None:
    result = planned("cruise", speed)
    wanted = speed or 1.5433333333333332
    assert result.trajectory is not None
    settled = result.trajectory.t >= SETTLED_AFTER_S
    surge = result.trajectory.water_velocity[settled, 0]
    assert np.all(np.abs(surge / wanted - 1.0) <= 0.02), (surge.min(), surge.max())
    assert result.stats.mean_speed_mps == pytest.approx(wanted, rel=0.02)


def test_min_energy_uses_less_energy_than_min_time_and_no_more_than_cruise_at_its_eta(
        ) -> None:
    fastest, cruise = planned("min_time"), planned("cruise")
    assert cruise.stats.eta_s is not None
    frugal = planned("min_energy", arrive_by=cruise.stats.eta_s)
    energies = [r.stats.energy_j for r in (fastest, cruise, frugal)]
    assert all(e is not None for e in energies)
    assert frugal.stats.energy_j < fastest.stats.energy_j  # type: ignore[operator]
    assert frugal.stats.energy_j <= cruise.stats.energy_j  # type: ignore[operator]
    assert frugal.stats.arrives_by_deadline is True
    assert fastest.stats.duration_s < cruise.stats.duration_s  # type: ignore[operator]


@pytest.mark.parametrize("kind", ["cruise", "min_time", "min_energy"])
def test_the_energy_figure_agrees_with_an_independent_integration(kind: str) -> None:
    result = planned(kind)
    payload = result.to_json()
    stats = payload["stats"]
    independent = _independent_energy(payload["trajectory"], HOTEL_W)
    assert stats["energy_j"] == pytest.approx(independent, rel=0.005)
    assert stats["energy_j"] == pytest.approx(stats["propulsive_energy_j"]
                                              + stats["hotel_energy_j"], abs=0.2)
    assert stats["hotel_energy_j"] == pytest.approx(HOTEL_W * stats["duration_s"], rel=1e-3)
    assert stats["eta_s"] == pytest.approx(payload["trajectory"][-1]["t"], abs=1e-3)
    assert stats["objective"]["kind"] == kind


def test_every_stage_flies_the_requested_speed() -> None:
    result = planned("cruise", 1.3)
    assert result.stats.rkp_path is not None and result.stats.pruned is not None
    assert result.stats.rkp_path.mean_speed_mps == pytest.approx(1.3, rel=0.03)
    assert result.stats.pruned.mean_speed_mps == pytest.approx(1.3, rel=0.03)


@pytest.mark.parametrize(("options", "field", "words"), [
    ({"kind": "fastest"}, "objective", "must be one of cruise, min_time, min_energy"),
    ({"speed": -1.0}, "speed", "positive finite"),
    ({"speed": float("nan")}, "speed", "positive finite"),
    ({"kind": "cruise", "arrive_by_s": 100.0}, "arrive_by_s", "only applies to min_energy"),
])
def test_bad_options_are_rejected_naming_the_field(options: dict[str, Any], field: str,
                                                   words: str) -> None:
    rejection = parse_objective(**options)
    assert isinstance(rejection, Rejection)
    assert rejection.field == field and words in rejection.reason


@pytest.mark.parametrize(("objective", "field", "words"), [
    (Objective(ObjectiveKind.CRUISE, speed=3.0), "speed", "beyond reach"),
    (Objective(ObjectiveKind.MIN_ENERGY, arrive_by_s=10.0), "arrive_by_s", "too soon"),
])
def test_objectives_the_vehicle_cannot_fly_are_rejected(objective: Objective, field: str,
                                                        words: str) -> None:
    rejection = build_problem(builtin_scenario(SCENARIO), objective)
    assert isinstance(rejection, Rejection)
    assert rejection.status is PlanStatus.INVALID_PROBLEM
    assert rejection.field == field and words in rejection.reason


def test_the_problem_vehicle_flies_the_planning_speed() -> None:
    assert _problem(Objective(ObjectiveKind.CRUISE, 1.2)).vehicle.cruise_speed == 1.2
    capped = _problem(Objective(ObjectiveKind.MIN_TIME, 1.0))
    assert capped.vehicle.cruise_speed == 1.0
    assert _problem(Objective(ObjectiveKind.MIN_TIME, 2.0)).vehicle.cruise_speed == \
        pytest.approx(1.5433333333333332)


def test_lrk_sections_fly_the_requested_speed() -> None:
    result = planned("cruise", 1.3)
    assert result.trajectory is not None
    problem = _problem(Objective(ObjectiveKind.CRUISE, 1.3))
    k = int(np.searchsorted(result.trajectory.t, 150.0))
    blocker = {"id": "new", "type": "sphere", "radius": 10.0,
               "center": result.trajectory.states[k, :3].tolist()}
    update = ObstacleUpdate(static=(parse_obstacle(blocker, "new"),))
    repaired = Replanner(problem, budget=5.0, refine=False).replan(result.trajectory, 1, 80.0,
                                                                   update)
    assert repaired.stats.section_t is not None, repaired.tried
    start, end = repaired.stats.section_t
    inside = (repaired.trajectory.t >= start + 10.0) & (repaired.trajectory.t <= end)
    surge = repaired.trajectory.water_velocity[inside, 0]
    assert inside.any() and np.all(np.abs(surge / 1.3 - 1.0) <= 0.03), (surge.min(), surge.max())
