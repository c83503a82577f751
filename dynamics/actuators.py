"""Actuator model: fin servos and propeller, discretised exactly per step.

Fins follow a first-order lag of time constant ``fin_tau`` towards their
command, their slew is limited to ``fin_rate_max`` and their deflection
saturates at ``+-fin_max`` (+-15 deg, Table 1).  Thrust follows a
first-order lag of ``thrust_tau`` and is held inside
``[thrust_min, thrust_max]``.  All limits live in ``vehicle.toml``.
"""

from __future__ import annotations

import math

import casadi as ca

from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.state import Expr


def _clip(value: Expr, low: float | Expr, high: float | Expr) -> Expr:
    return ca.fmin(ca.fmax(value, low), high)


def actuator_step(actual: Expr, command: Expr, dt: float, p: VehicleParameters) -> Expr:
    """Actuator positions after one step ``dt`` (s).

    Parameters
    ----------
    actual : [rudder (rad), elevator (rad), thrust (N)] at the start of the step.
    command : the autopilot's commands, same layout.
    """
    fin_gain = 1.0 - math.exp(-dt / p.fin_tau)
    thrust_gain = 1.0 - math.exp(-dt / p.thrust_tau)
    max_slew = p.fin_rate_max * dt
    fins = []
    for i in (0, 1):
        target = _clip(command[i], -p.fin_max, p.fin_max)
        slew = _clip(fin_gain * (target - actual[i]), -max_slew, max_slew)
        fins.append(_clip(actual[i] + slew, -p.fin_max, p.fin_max))
    thrust_cmd = _clip(command[2], p.thrust_min, p.thrust_max)
    thrust = actual[2] + thrust_gain * (thrust_cmd - actual[2])
    return ca.vertcat(fins[0], fins[1], thrust)
