"""Actuator model: fin servos and propeller, discretised exactly per step.

Fins follow a first-order lag of time constant ``fin_tau`` towards their
command, their slew is limited to ``fin_rate_max`` and their deflection
saturates at ``+-fin_max`` (+-15 deg, Table 1).  Thrust follows a
first-order lag of ``thrust_tau`` and is held inside
``[thrust_min, thrust_max]``.  All limits live in ``vehicle.toml``.

The steepest thrust change that lag allows, the full range over one time
constant (:func:`thrust_rate_max`, 40 N/s on the default vehicle), is the
thrust slew limit of everything else that applies controls (the tracker,
the mission's plant) and of the flyability check.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from rksp.dynamics.current import STILL_WATER, CurrentField, relative_velocity
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.state import Expr, U


def thrust_rate_max(p: VehicleParameters) -> float:
    """The thrust slew limit (N/s): the thrust range over the propeller's time constant,
    the steepest rate of its first-order lag."""
    return (p.thrust_max - p.thrust_min) / p.thrust_tau


def slew_limits(p: VehicleParameters, dt: float) -> tuple[float, float, float]:
    """Largest change (rad, rad, N) of rudder, elevator and thrust in ``dt`` s."""
    return p.fin_rate_max * dt, p.fin_rate_max * dt, thrust_rate_max(p) * dt


def trimmed(p: VehicleParameters, x: np.ndarray,
            current: CurrentField = STILL_WATER) -> np.ndarray:
    """The actuators a run starts with at vehicle state ``x``: fins centred (rad) and the
    thrust (N) that balances the surge drag at its speed through the water in
    ``current``, within the thrust limits."""
    u = float(x[U]) if current.is_still else float(relative_velocity(x[None, :], current)[0, 0])
    return np.array([0.0, 0.0, float(np.clip(-p.Xuu * u * abs(u), p.thrust_min,
                                              p.thrust_max))])


def _symbolic(*values: object) -> bool:
    return any(isinstance(v, ca.SX | ca.MX | ca.DM) for v in values)


def _clip(value: Expr, low: float | Expr, high: float | Expr) -> Expr:
    if _symbolic(value, low, high):
        return ca.fmin(ca.fmax(value, low), high)
    return np.minimum(np.maximum(value, low), high)


def _lag_gains(dt: float | Expr, p: VehicleParameters) -> tuple[Expr, Expr]:
    """The share of the way to its command a fin and the propeller cover in ``dt`` s
    (first-order lags, exact): ``1 - exp(-dt / tau)``."""
    exp = ca.exp if _symbolic(dt) else math.exp
    return 1.0 - exp(-dt / p.fin_tau), 1.0 - exp(-dt / p.thrust_tau)


def actuator_step(actual: Expr, command: Expr, dt: float | Expr,
                  p: VehicleParameters) -> Expr:
    """Actuator positions after one step ``dt`` (s).

    Parameters
    ----------
    actual : [rudder (rad), elevator (rad), thrust (N)] at the start of the step.
    command : the autopilot's commands, same layout.
    """
    fin_gain, thrust_gain = _lag_gains(dt, p)
    max_slew = p.fin_rate_max * dt
    fins = []
    for i in (0, 1):
        target = _clip(command[i], -p.fin_max, p.fin_max)
        slew = _clip(fin_gain * (target - actual[i]), -max_slew, max_slew)
        fins.append(_clip(actual[i] + slew, -p.fin_max, p.fin_max))
    thrust_cmd = _clip(command[2], p.thrust_min, p.thrust_max)
    thrust = actual[2] + thrust_gain * (thrust_cmd - actual[2])
    if _symbolic(actual, command, dt):
        return ca.vertcat(fins[0], fins[1], thrust)
    return np.array([fins[0], fins[1], thrust], dtype=float)


def drive_actuators(actual: Expr, desired: Expr, dt: float | Expr,
                    p: VehicleParameters) -> Expr:
    """Actuator positions after ``dt`` (s) when a controller wants them at ``desired``
    (rad, rad, N): it commands through the lags (the command that lands on ``desired``
    in one step, ``actual + (desired - actual) / (1 - exp(-dt / tau))``), and
    :func:`actuator_step` applies the lag, slew and range limits to it.  The tracker and
    the mission's plant apply their controls through this; numpy or CasADi."""
    fin_gain, thrust_gain = _lag_gains(dt, p)
    gains = (ca.vertcat(fin_gain, fin_gain, thrust_gain) if _symbolic(actual, desired, dt)
             else np.array([fin_gain, fin_gain, thrust_gain], dtype=float))
    command = actual + (desired - actual) / gains
    return actuator_step(actual, command, dt, p)
