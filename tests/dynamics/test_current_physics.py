"""The model in a current: drift, a displaced turning circle, the autopilot's speed through
the water, and the kinematics over ground."""

from __future__ import annotations

import numpy as np
import pytest

from rksp.dynamics.current import (
    STILL_WATER,
    CurrentField,
    DepthProfile,
    UniformCurrent,
    relative_velocity,
)
from rksp.dynamics.model import J1
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.simulator import ClosedLoopSimulator

P = VehicleParameters.default()
CURRENT = UniformCurrent((0.3, -0.4, 0.0))


def _moving_with(x: np.ndarray, current: CurrentField, surge_through_water: float) -> np.ndarray:
    """``x`` with its velocity over ground set to surge through the water plus the current."""
    x = x.copy()
    x[6:9] = 0.0
    x[6:9] = -relative_velocity(x[None, :], current)[0]
    x[6] += surge_through_water
    return x


def test_with_zero_thrust_the_vehicle_drifts_at_the_current_velocity() -> None:
    sim = ClosedLoopSimulator(P, current=CURRENT)
    x0 = np.zeros(12)
    x0[2], x0[5] = 20.0, 0.7
    states = sim.open_loop(_moving_with(x0, CURRENT, 0.0), np.zeros((600, 3)))
    drift = (states[-1, :3] - states[0, :3]) / 60.0
    np.testing.assert_allclose(drift[:2], CURRENT.velocity[:2], atol=1e-6)
    np.testing.assert_allclose(relative_velocity(states, CURRENT), 0.0, atol=1e-6)


def test_a_depth_profile_carries_the_vehicle_with_its_layer() -> None:
    profile = DepthProfile((0.0, 40.0), ((0.0, 0.5, 0.0), (0.0, -0.5, 0.0)))
    sim = ClosedLoopSimulator(P, current=profile)
    x0 = np.zeros(12)
    x0[2] = 30.0                       # 3/4 of the way down: east component -0.25 m/s
    states = sim.open_loop(_moving_with(x0, profile, 0.0), np.zeros((300, 3)))
    drift = (states[-1, :3] - states[0, :3]) / 30.0
    np.testing.assert_allclose(drift[:2], [0.0, -0.25], atol=1e-6)


def test_the_turning_circle_is_displaced_downstream_by_the_current_times_the_period() -> None:
    still, moving = ClosedLoopSimulator(P), ClosedLoopSimulator(P, current=CURRENT)
    x0 = np.zeros(12)
    x0[2], x0[6] = 20.0, P.cruise_speed
    turn = np.tile([0.15, 0.0, -P.Xuu * P.cruise_speed**2], (3000, 1))
    in_still = still.open_loop(x0, turn)
    in_current = moving.open_loop(_moving_with(x0, CURRENT, P.cruise_speed), turn)
    heading = np.unwrap(in_still[:, 5])
    k = int(np.nonzero(np.abs(heading - heading[0]) >= 2 * np.pi)[0][0])
    period = 0.1 * k
    assert 10.0 < period < 200.0
    np.testing.assert_allclose(in_current[k, :3] - in_still[k, :3],
                               np.array(CURRENT.velocity) * period, atol=1e-5)
    # the motion through the water is the same turn
    np.testing.assert_allclose(relative_velocity(in_current, CURRENT)[:k],
                               in_still[:k, 6:9], atol=1e-6)


def test_the_autopilot_holds_the_speed_through_the_water_in_a_head_current() -> None:
    head = UniformCurrent((-0.5, 0.0, 0.0))
    sim = ClosedLoopSimulator(P, current=head)
    x0 = np.zeros(12)
    x0[2] = 20.0
    start = _moving_with(x0, head, P.cruise_speed)
    roll = sim.rollout(sim.initial_state(start), np.array([0.0, 20.0, P.cruise_speed]), 1200)
    through_water = relative_velocity(roll.states[-100:], head)[:, 0]
    np.testing.assert_allclose(through_water, P.cruise_speed, rtol=0.01)
    ground = np.diff(roll.states[-100:, 0]).mean() / sim.dt
    assert ground == pytest.approx(P.cruise_speed - 0.5, rel=0.02)


def test_the_position_rate_is_the_velocity_over_ground_rotated_by_j1() -> None:
    sim = ClosedLoopSimulator(P, current=CURRENT)
    x0 = np.zeros(12)
    x0[2], x0[4], x0[5] = 20.0, 0.1, 1.0
    start = _moving_with(x0, CURRENT, 1.2)
    roll = sim.rollout(sim.initial_state(start), np.array([0.3, 25.0, 1.2]), 200)
    k = 100
    rate = (roll.states[k + 1, :3] - roll.states[k - 1, :3]) / (2 * sim.dt)
    rotation = np.asarray(J1(*roll.states[k, 3:6]))
    np.testing.assert_allclose(rate, rotation @ roll.states[k, 6:9], atol=2e-3)


def test_still_water_is_the_default_model() -> None:
    assert ClosedLoopSimulator(P).current is STILL_WATER
