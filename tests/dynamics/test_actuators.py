"""The actuator model every stage applies its controls through: lag, slew and range."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from rksp.dynamics.actuators import actuator_step, drive_actuators, thrust_rate_max
from rksp.dynamics.parameters import VehicleParameters

P = VehicleParameters.default()
DT = 0.1


def test_a_reachable_wish_is_met_in_one_step() -> None:
    actual = np.array([0.0, 0.01, 10.0])
    wanted = np.array([0.02, -0.01, 11.0])        # within one step's slew and lag
    assert np.allclose(drive_actuators(actual, wanted, DT, P), wanted)


def test_fins_slew_at_their_rate_and_stay_in_range() -> None:
    actual = np.array([0.0, 0.24, 10.0])
    reached = drive_actuators(actual, np.array([1.0, 1.0, 10.0]), DT, P)
    assert reached[0] == pytest.approx(P.fin_rate_max * DT)       # slew-limited
    # near the stop the lag limits: the command saturates at fin_max
    lag = 1.0 - np.exp(-DT / P.fin_tau)
    assert reached[1] == pytest.approx(0.24 + lag * (P.fin_max - 0.24))
    assert reached[1] <= P.fin_max


def test_thrust_follows_its_lag_never_faster_than_the_thrust_slew() -> None:
    thrust, history = P.thrust_min, []
    for _ in range(20):
        thrust = float(drive_actuators(np.array([0.0, 0.0, thrust]),
                                       np.array([0.0, 0.0, P.thrust_max]), DT, P)[2])
        history.append(thrust)
    steps = np.diff([P.thrust_min, *history]) / DT
    assert steps.max() <= thrust_rate_max(P)
    # exactly the first-order lag towards full thrust, commanded at its bound
    expected = P.thrust_max * (1.0 - np.exp(-DT * np.arange(1, 21) / P.thrust_tau))
    assert np.allclose(history, expected)


def test_numpy_and_casadi_give_the_same_positions() -> None:
    rng = np.random.default_rng(3)
    a, w, h = ca.SX.sym("a", 3), ca.SX.sym("w", 3), ca.SX.sym("h")
    symbolic = ca.Function("drive", [a, w, h], [drive_actuators(a, w, h, P)])
    stepped = ca.Function("step", [a, w], [actuator_step(a, w, DT, P)])
    for _ in range(50):
        actual = np.array([*rng.uniform(-P.fin_max, P.fin_max, 2), rng.uniform(0.0, 20.0)])
        wanted = actual + rng.normal(0.0, [0.1, 0.1, 5.0])
        assert np.allclose(np.asarray(symbolic(actual, wanted, DT)).ravel(),
                           drive_actuators(actual, wanted, DT, P), atol=1e-12)
        command = wanted + rng.normal(0.0, [0.1, 0.1, 5.0])
        assert np.allclose(np.asarray(stepped(actual, command)).ravel(),
                           actuator_step(actual, command, DT, P), atol=1e-12)
