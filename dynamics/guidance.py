"""Line-of-sight guidance: autopilot references that fly the vehicle to a point.

``psi_cmd = psi + sat(wrap(bearing - psi), +-yaw_cmd_step_max)`` (the
Table 1 limit of 30 deg per command, re-applied every control step),
``z_cmd`` = the target's depth, ``u_cmd`` = the cruise speed.  Used where a
path is followed through waypoints (NPO pruning, mission simulation).
"""

from __future__ import annotations

import casadi as ca

from rksp.dynamics.autopilot import wrap_angle
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.state import PSI, Expr


def line_of_sight(x: Expr, target: Expr, p: VehicleParameters) -> Expr:
    """Autopilot reference ``[psi_cmd, z_cmd, u_cmd]`` towards ``target`` (m, NED)."""
    bearing = ca.atan2(target[1] - x[1], target[0] - x[0])
    change = wrap_angle(bearing - x[PSI])
    limit = p.yaw_cmd_step_max
    psi_cmd = x[PSI] + ca.fmin(ca.fmax(change, -limit), limit)
    return ca.vertcat(psi_cmd, target[2], p.cruise_speed)
