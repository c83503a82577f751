"""The certificate's tracked flight: compiled in chunks, it is the step-by-step flight."""

from __future__ import annotations

import math

import numpy as np

from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.tracking import FineStepper, lqr_gain, track, tracked_control


def _step_by_step(p: VehicleParameters, nodes: np.ndarray, actuators: np.ndarray,
                  T: float, u_start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The tracked flight one fine step at a time in numpy (the oracle)."""
    n = len(nodes) - 1
    m = max(1, math.ceil(T / n / 0.1 - 1e-9))
    step = T / n / m
    stepper, gain = FineStepper(p), lqr_gain(p, round(step, 6))
    fraction = (np.arange(m) + 0.5) / m
    ramp = (actuators[:-1, None, :] + fraction[None, :, None]
            * np.diff(actuators, axis=0)[:, None, :]).reshape(n * m, -1)
    reference = [nodes[0]]
    for k in range(n):
        x = nodes[k]
        for j in range(m):
            x = stepper(x, ramp[k * m + j], step)
            reference.append(x)
    x, previous = nodes[0].copy(), u_start.copy()
    flown, applied = [x.copy()], []
    for j in range(n * m):
        u = tracked_control(p, gain, x, reference[j], ramp[j], previous, step)
        x = stepper(x, u, step)
        flown.append(x.copy())
        applied.append(u)
        previous = u
    return np.asarray(flown), np.asarray(applied)


def test_the_compiled_tracked_flight_is_the_step_by_step_one() -> None:
    p = VehicleParameters.default()
    n, T = 8, 61.3                                # fine step 61.3 / 8 / 77 s, not 0.1
    x0 = np.zeros(12)
    x0[2], x0[6] = 20.0, p.cruise_speed
    thrust = -p.Xuu * p.cruise_speed**2
    actuators = np.column_stack([0.05 * np.sin(np.arange(n + 1)), 0.03 * np.cos(np.arange(n + 1)),
                                 np.full(n + 1, thrust)])
    stepper = FineStepper(p)
    nodes = [x0]
    for k in range(n):          # nodes a little off the ramp's own flight: the feedback acts
        x = nodes[-1]
        for _ in range(10):
            x = stepper(x, actuators[k], T / n / 10)
        nodes.append(x + np.r_[0.3, -0.2, 0.1, np.zeros(9)])
    nodes_arr = np.asarray(nodes)
    flight = track(p, nodes_arr, actuators, T, actuators[0])
    states, applied = _step_by_step(p, nodes_arr, actuators, T, actuators[0])
    assert flight.states.shape == states.shape and flight.controls.shape == applied.shape
    assert np.abs(flight.states - states).max() < 1e-9
    assert np.abs(flight.controls - applied).max() < 1e-12
    assert np.allclose(flight.t[-1], T)
