"""The low-level autopilot the planner's steer function flies.

Three decoupled cascades, evaluated once per control step ``dt``:

- heading: ``psi_rate_ref = sat(k_psi * wrap(psi_cmd - psi), +-yaw_rate_max)``,
  then a PI loop on the Euler yaw rate drives the rudder;
- depth/pitch: ``theta_ref = -sat(k_z * e_z + k_zi * int e_z, +-pitch_cmd_max)``
  (nose down to go deeper), ``theta_rate_ref = sat(k_theta * (theta_ref - theta),
  +-pitch_rate_max)``, then a PI loop on the Euler pitch rate drives the elevator;
- speed: thrust = drag feed-forward ``-Xuu u_cmd^2`` plus PI on surge speed.

Limits (Table 1): commanded pitch +-12 deg (the reference is held 0.5 deg
inside, so the actual pitch stays within +-12 deg), pitch and yaw rate
references +-3 deg/s (held 0.15 deg/s inside, for the same reason), fins
+-15 deg.  Every integrator uses clamping anti-windup: it only integrates
while the output it feeds is not saturated.  The +-30 deg per-command
heading limit belongs to guidance (:func:`limit_heading_command`), so the
autopilot itself accepts any heading command.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from rksp.dynamics.current import STILL_WATER, CurrentField, relative_velocity
from rksp.dynamics.model import euler_rates
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.state import PHI, PSI, THETA, Expr, Q, R, U, V, W, Z

#: integrator states of the autopilot: yaw-rate, pitch-rate, depth and speed errors
N_INTEGRATORS = 4


@dataclass(frozen=True)
class AutopilotGains:
    """Loop gains (design values, tuned on the default vehicle at 1.54 m/s)."""

    k_psi: float = 0.25      # 1/s, heading error -> yaw-rate reference
    k_r: float = 2.0         # rad / (rad/s), yaw-rate error -> rudder
    k_ri: float = 2.0        # rad / rad, integral of yaw-rate error -> rudder
    k_v: float = -3.0        # rad/(m/s), sway velocity -> rudder (yaw-sway mode)
    k_z: float = 0.06        # rad/m, depth error -> pitch reference
    k_zi: float = 0.0005     # rad/(m s), integral of depth error -> pitch reference
    k_theta: float = 0.6     # 1/s, pitch error -> pitch-rate reference
    k_q: float = 2.0         # rad / (rad/s), pitch-rate error -> elevator
    k_qi: float = 2.0        # rad / rad, integral of pitch-rate error -> elevator
    k_w: float = 3.0         # rad/(m/s), heave velocity -> elevator (heave-pitch mode)
    k_u: float = 20.0        # N/(m/s), speed error -> thrust
    pitch_margin: float = 0.008726646259971648  # rad (0.5 deg) kept below the pitch limit
    rate_margin: float = 0.0026179938779914945  # rad/s (0.15 deg/s) kept below the rate limits
    k_ui: float = 2.0        # N/m, integral of speed error -> thrust


def wrap_angle(angle: Expr) -> Expr:
    """Wrap an angle (rad) to (-pi, pi]."""
    return ca.atan2(ca.sin(angle), ca.cos(angle))


def limit_heading_command(psi: float, psi_desired: float, p: VehicleParameters) -> float:
    """Guidance rule of Table 1: a heading command differs from the current
    heading ``psi`` by at most ``yaw_cmd_step_max`` (30 deg).  Radians."""
    change = float(np.arctan2(np.sin(psi_desired - psi), np.cos(psi_desired - psi)))
    return psi + float(np.clip(change, -p.yaw_cmd_step_max, p.yaw_cmd_step_max))


def _sat(value: Expr, limit: float) -> Expr:
    return ca.fmin(ca.fmax(value, -limit), limit)


def _pi_with_clamping(error: Expr, integral: Expr, kp: float, ki: float, limit: float,
                      dt: float) -> tuple[Expr, Expr]:
    """PI output saturated at ``+-limit``; the integral only grows while unsaturated."""
    candidate = integral + error * dt
    raw = kp * error + ki * candidate
    integral_next = ca.if_else(ca.fabs(raw) <= limit, candidate, integral)
    return _sat(kp * error + ki * integral_next, limit), integral_next


def autopilot(x: Expr, integrators: Expr, reference: Expr, dt: float, p: VehicleParameters,
              gains: AutopilotGains) -> tuple[Expr, Expr]:
    """Actuator commands and next integrator states for one control step.

    Parameters
    ----------
    x : vehicle state (12).
    integrators : the autopilot's integrator states (4).
    reference : ``[psi_cmd (rad), z_cmd (m), u_cmd (m/s)]``.
    dt : control period (s).

    Returns
    -------
    command : ``[rudder (rad), elevator (rad), thrust (N)]`` before actuator dynamics.
    integrators_next : (4).
    """
    phi, theta, psi = x[PHI], x[THETA], x[PSI]
    u, v, w, q, r = x[U], x[V], x[W], x[Q], x[R]
    theta_rate, psi_rate = euler_rates(phi, theta, q, r)
    psi_cmd, z_cmd, u_cmd = reference[0], reference[1], reference[2]
    g = gains

    # the rate references stay rate_margin inside the limits: the PI loops' overshoot
    # (about 0.1 deg/s) then keeps the actual rates within them
    psi_rate_ref = _sat(g.k_psi * wrap_angle(psi_cmd - psi), p.yaw_rate_max - g.rate_margin)
    # Nuudr < 0: positive rudder yaws to port, hence the minus sign.
    rudder_neg, i_r = _pi_with_clamping(psi_rate_ref - psi_rate, integrators[0],
                                        g.k_r, g.k_ri, p.fin_max, dt)

    depth_error = z_cmd - x[Z]
    # the reference stays pitch_margin inside the limit, so the pitch loop's small
    # overshoot keeps the actual pitch within +-pitch_cmd_max
    pitch_ref_neg, i_z = _pi_with_clamping(depth_error, integrators[2], g.k_z,
                                           g.k_zi, p.pitch_cmd_max - g.pitch_margin, dt)
    theta_rate_ref = _sat(g.k_theta * (-pitch_ref_neg - theta),
                          p.pitch_rate_max - g.rate_margin)
    # Muuds < 0: positive elevator pitches nose down, hence the minus sign.
    elevator_neg, i_q = _pi_with_clamping(theta_rate_ref - theta_rate, integrators[1],
                                          g.k_q, g.k_qi, p.fin_max, dt)

    feed_forward = -p.Xuu * u_cmd * ca.fabs(u_cmd)
    speed_error = u_cmd - u
    i_u_candidate = integrators[3] + speed_error * dt
    raw = feed_forward + g.k_u * speed_error + g.k_ui * i_u_candidate
    inside = ca.logic_and(raw >= p.thrust_min, raw <= p.thrust_max)
    i_u = ca.if_else(inside, i_u_candidate, integrators[3])
    thrust = ca.fmin(ca.fmax(feed_forward + g.k_u * speed_error + g.k_ui * i_u,
                             p.thrust_min), p.thrust_max)

    rudder = _sat(-rudder_neg + g.k_v * v, p.fin_max)
    elevator = _sat(-elevator_neg + g.k_w * w, p.fin_max)
    command = ca.vertcat(rudder, elevator, thrust)
    return command, ca.vertcat(i_r, i_q, i_z, i_u)


def bumpless_integrators(x: np.ndarray, actuators: np.ndarray, u_cmd: float,
                         p: VehicleParameters, gains: AutopilotGains,
                         current: CurrentField = STILL_WATER) -> np.ndarray:
    """Integrator states (4) under which the autopilot, in steady tracking (zero rate
    errors) at vehicle state ``x`` and speed command ``u_cmd`` (m/s), commands the
    ``actuators`` it holds (rudder rad, elevator rad, thrust N): the bumpless start of a
    flight taken over mid-way, where empty integrators would step the fins.  The depth
    integrator, a slow trim of the pitch reference, starts empty.  The autopilot senses
    the velocity through the water in ``current``, as in the closed-loop step."""
    g = gains
    rudder, elevator, thrust = (float(a) for a in actuators)
    u, v, w = (x[U], x[V], x[W]) if current.is_still else relative_velocity(x, current)
    i_r = (g.k_v * float(v) - rudder) / g.k_ri
    i_q = (g.k_w * float(w) - elevator) / g.k_qi
    feed_forward = -p.Xuu * u_cmd * abs(u_cmd)
    i_u = (thrust - feed_forward - g.k_u * (u_cmd - float(u))) / g.k_ui
    return np.array([i_r, i_q, 0.0, i_u])
