"""The mission's world: disturbances (validated), true tracks, noisy reports, the plant."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from rksp.dynamics.parameters import VehicleParameters
from rksp.mission.world import (
    DRAG_COEFFICIENTS,
    Disturbances,
    TrueTrack,
    VelocityChange,
    World,
    executed_flyability,
    plant_vehicle,
)
from tests.mission.runs import builtin
from tests.mission.truth import moving_gaps, true_centres


@pytest.mark.parametrize(("fields", "named"), [
    ({"report_noise_m": -0.5}, "report_noise_m"),
    ({"report_noise_m": math.nan}, "report_noise_m"),
    ({"report_noise_m": "1"}, "report_noise_m"),
    ({"plant_drag_factor": 0.0}, "plant_drag_factor"),
    ({"plant_drag_factor": math.inf}, "plant_drag_factor"),
    ({"seed": -1}, "seed"),
    ({"seed": 1.5}, "seed"),
    ({"velocity_change": ("m1", 5.0, (1.0, 0.0, 0.0))}, "velocity_change"),
])
def test_disturbances_validation_names_the_field(fields: dict[str, Any], named: str) -> None:
    with pytest.raises(ValueError, match=rf"^{named}: "):
        Disturbances(**fields)


@pytest.mark.parametrize(("fields", "named"), [
    ({"obstacle_id": ""}, "velocity_change.obstacle_id"),
    ({"delay_s": -1.0}, "velocity_change.delay_s"),
    ({"delay_s": math.inf}, "velocity_change.delay_s"),
    ({"velocity_m_s": (1.0, 0.0)}, "velocity_change.velocity_m_s"),
    ({"velocity_m_s": (1.0, math.nan, 0.0)}, r"velocity_change.velocity_m_s\[1\]"),
])
def test_velocity_change_validation_names_the_field(fields: dict[str, Any], named: str
                                                    ) -> None:
    values: dict[str, Any] = {"obstacle_id": "m1", "delay_s": 5.0,
                              "velocity_m_s": (1.0, 0.0, 0.0)} | fields
    with pytest.raises(ValueError, match=rf"^{named}: "):
        VelocityChange(**values)


def test_the_default_disturbs_nothing() -> None:
    nominal = VehicleParameters.default()
    assert Disturbances() == Disturbances(0.0, None, 1.0, 0)
    assert plant_vehicle(nominal, Disturbances().plant_drag_factor) is nominal


def test_the_plant_has_more_quadratic_drag_and_nothing_else() -> None:
    nominal = VehicleParameters.default()
    plant = plant_vehicle(nominal, 1.1)
    for name in DRAG_COEFFICIENTS:
        assert getattr(plant, name) == pytest.approx(1.1 * getattr(nominal, name))
    others = [n for n in nominal.__dataclass_fields__ if n not in DRAG_COEFFICIENTS]
    assert all(getattr(plant, n) == getattr(nominal, n) for n in others)
    assert plant.max_speed == pytest.approx(nominal.max_speed / math.sqrt(1.1))
    # so much drag that the cruise speed is out of reach: no valid vehicle
    with pytest.raises(ValueError, match=r"^plant_drag_factor: "):
        plant_vehicle(nominal, 3.0)


def test_a_velocity_change_of_no_moving_obstacle_names_the_field() -> None:
    _, problem = builtin("dynamic")
    change = VelocityChange("nope", 5.0, (1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"^velocity_change.obstacle_id: .*'nope'"):
        World(problem, Disturbances(velocity_change=change))


def _looking_at(centre: np.ndarray, distance: float) -> np.ndarray:
    """A vehicle state ``distance`` m west of ``centre``, heading east at it."""
    x = np.zeros(12)
    x[:3] = centre - np.array([distance, 0.0, 0.0])
    return x


def test_the_obstacle_turns_after_its_first_sighting_and_reports_are_seeded_noise() -> None:
    raw, problem = builtin("dynamic")
    m1 = next(ob for ob in raw["moving_obstacles"] if ob["id"] == "m1")
    change = VelocityChange("m1", 15.0, (0.0, -0.9, 0.1))
    noisy = Disturbances(report_noise_m=1.5, velocity_change=change, seed=7)
    world = World(problem, noisy)
    seen_at = 20.0
    here = true_centres(m1, np.array([seen_at]))[0]
    trigger, in_view = world.ping(seen_at, _looking_at(here, 40.0))
    assert trigger == "moving obstacle m1 detected" and in_view
    assert world.first_seen == {"m1": seen_at}
    t = np.array([0.0, 20.0, 34.9, 35.0, 60.0, 200.0])
    turn = (seen_at + change.delay_s, change.velocity_m_s)
    track = world.tracks["m1"]
    assert np.allclose([track.at(float(s)).center for s in t], true_centres(m1, t, turn))
    assert np.allclose(track.at(60.0).velocity, change.velocity_m_s)
    # reports: the true position plus N(0, 1.5 m) per axis, the true velocity of the moment
    reports = [world.update(60.0).moving[0] for _ in range(2000)]
    errors = np.array([r.obstacle.center for r in reports]) - true_centres(m1, t[4:5], turn)
    assert np.allclose(errors.mean(axis=0), 0.0, atol=0.15)
    assert np.allclose(errors.std(axis=0), 1.5, rtol=0.08)
    assert all(r.stamp == 60.0 and np.allclose(r.obstacle.velocity, change.velocity_m_s)
               for r in reports[:5])
    again = World(problem, noisy)
    again.ping(seen_at, _looking_at(here, 40.0))
    assert np.array_equal(again.update(60.0).moving[0].obstacle.center,
                          reports[0].obstacle.center)
    # without noise a report is the truth
    exact = World(problem, Disturbances(velocity_change=change))
    exact.ping(seen_at, _looking_at(here, 40.0))
    assert np.array_equal(exact.update(60.0).moving[0].obstacle.center,
                          exact.tracks["m1"].at(60.0).center)


def test_the_executed_flight_is_checked_against_the_turned_track() -> None:
    raw, problem = builtin("dynamic")
    m1 = next(ob for ob in raw["moving_obstacles"] if ob["id"] == "m1")
    t = np.arange(0.0, 40.0, 0.1)
    states = np.zeros((len(t), 12))
    # a flight along the obstacle's straight track 12 m to its side, at its speed
    side = np.array([0.0, 0.0, 12.0])
    states[:, :3] = true_centres(m1, t) + side
    applied = np.zeros((len(t) - 1, 3))
    straight = executed_flyability(problem, t, states, applied).check("moving_clearance")
    assert straight.passed and straight.worst == pytest.approx(12.0 - m1["radius"])
    # the obstacle turns into the flight at t = 10 s: the check sees the true track
    turn = (10.0, (np.asarray(m1["velocity"]) + np.array([0.0, 0.0, 1.0])).tolist())
    track = TrueTrack(next(ob for ob in problem.scenario.moving_obstacles if ob.id == "m1"))
    track.change_velocity(*turn)
    others = [TrueTrack(ob) for ob in problem.scenario.moving_obstacles if ob.id != "m1"]
    report = executed_flyability(problem, t, states, applied, tracks=[track, *others])
    assert report is not None and not report.passed and "moving_clearance" in report.failed
    check = report.check("moving_clearance")
    truth = moving_gaps(m1, t, states[:, :3], turn)
    assert check.worst == pytest.approx(truth.min())
    assert check.first_index == int(np.argmax(truth < raw["clearance"]))


def test_a_velocity_change_is_stored_as_floats() -> None:
    change = VelocityChange("m1", 5, [1, 0, 0.5])  # a list, integers
    assert change.velocity_m_s == (1.0, 0.0, 0.5) and change.delay_s == 5.0
    assert hash(Disturbances(velocity_change=change)) == hash(
        Disturbances(velocity_change=VelocityChange("m1", 5.0, (1.0, 0.0, 0.5))))
