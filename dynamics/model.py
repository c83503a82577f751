"""The 6-DOF AUV model, equations (3)-(11) of the seed paper, in CasADi.

This is the one symbolic definition of the vehicle: the simulator
integrates it, the optimiser (``planner``) uses the same expression as its
dynamics constraint.  ``M nu_dot + C(nu) nu + D(nu) nu + g(eta) = tau``:

- kinematics ``eta_dot = J(eta) nu`` with Fossen's ZYX ``J1`` (eq. 4) and
  ``J2`` (eq. 5), NED with z = depth;
- ``M`` rigid-body plus added mass (eq. 7), constant, inverted once;
- ``C_RB(nu) nu`` the rigid-body Coriolis and centripetal terms (eq. 8),
  written here with cross products about the body origin (centre of
  buoyancy);
- ``D(nu) nu`` Prestero's non-linear damping and added-mass cross terms
  (eq. 9);
- ``g(eta)`` hydrostatics (eq. 10, Fossen's signs);
- ``tau`` propeller and fin lift (eq. 11).

In a current (:mod:`rksp.dynamics.current`) the state's velocity ``nu`` stays
the body-frame velocity over ground, so the kinematics are unchanged; the
forces see the velocity through the water ``nu_r = nu - nu_c``, ``nu_c =
[J1^T v_c(eta1); 0]``, and the model is Fossen's for an irrotational current
(his Property 10.1: ``M_RB nu_dot + C_RB(nu) nu = M_RB nu_r_dot + C_RB(nu_r)
nu_r`` for a current constant in NED): ``M nu_r_dot + C_RB(nu_r) nu_r +
D(nu_r) nu_r + g(eta) = tau(nu_r)``, with ``nu_dot = nu_r_dot + nu_c_dot`` and
``nu_c_dot = -omega x nu_c + J1^T (dv_c/deta1) eta1_dot`` (the rotation of the
body through the current, and the current's change along the path; the
forces of the water's own acceleration in a non-uniform field are neglected).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from rksp.dynamics.current import STILL_WATER, CurrentField
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.state import NU, NX, Expr


def J1(phi: Expr, theta: Expr, psi: Expr) -> Expr:
    """Body-to-NED rotation (eq. 4): ``[x, y, z]_dot = J1 [u, v, w]``."""
    cf, sf = ca.cos(phi), ca.sin(phi)
    ct, st = ca.cos(theta), ca.sin(theta)
    cp, sp = ca.cos(psi), ca.sin(psi)
    return ca.vertcat(
        ca.horzcat(cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st),
        ca.horzcat(sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf),
        ca.horzcat(-st, ct * sf, ct * cf),
    )


def J2(phi: Expr, theta: Expr) -> Expr:
    """Body rates to Euler-angle rates (eq. 5), singular at theta = +-90 deg."""
    cf, sf = ca.cos(phi), ca.sin(phi)
    ct, tt = ca.cos(theta), ca.tan(theta)
    return ca.vertcat(
        ca.horzcat(1, sf * tt, cf * tt),
        ca.horzcat(0, cf, -sf),
        ca.horzcat(0, sf / ct, cf / ct),
    )


def euler_rates(phi: Expr, theta: Expr, q: Expr, r: Expr) -> tuple[Expr, Expr]:
    """Pitch and yaw Euler-angle rates, rows 2 and 3 of ``J2`` (eq. 5).

    One definition for numpy and CasADi: the OCP's rate constraints, the
    certificate and the manoeuvre figures all use it.

    Parameters
    ----------
    phi, theta : roll and pitch (rad); numpy arrays or floats, or CasADi expressions.
    q, r : body pitch and yaw rates (rad/s), of the same kind and shape.

    Returns
    -------
    theta_rate, psi_rate : pitch and yaw Euler-angle rates (rad/s), singular at
        theta = +-90 deg.
    """
    symbolic = isinstance(phi, ca.SX | ca.MX | ca.DM)
    cos, sin = (ca.cos, ca.sin) if symbolic else (np.cos, np.sin)
    theta_rate = cos(phi) * q - sin(phi) * r
    psi_rate = (sin(phi) * q + cos(phi) * r) / cos(theta)
    return theta_rate, psi_rate


def mass_matrix(p: VehicleParameters) -> np.ndarray:
    """Rigid-body plus added-mass matrix ``M`` (eq. 7), 6x6, SI units."""
    m = p.m
    return np.array([
        [m - p.Xudot, 0.0, 0.0, 0.0, m * p.zg, -m * p.yg],
        [0.0, m - p.Yvdot, 0.0, -m * p.zg, 0.0, m * p.xg - p.Yrdot],
        [0.0, 0.0, m - p.Zwdot, m * p.yg, -m * p.xg - p.Zqdot, 0.0],
        [0.0, -m * p.zg, m * p.yg, p.Ixx - p.Kpdot, 0.0, 0.0],
        [m * p.zg, 0.0, -m * p.xg - p.Mwdot, 0.0, p.Iyy - p.Mqdot, 0.0],
        [-m * p.yg, m * p.xg - p.Nvdot, 0.0, 0.0, 0.0, p.Izz - p.Nrdot],
    ])


def rigid_body_coriolis(nu: Expr, p: VehicleParameters) -> Expr:
    """``C_RB(nu) nu`` (eq. 8): forces m (w x v + w x (w x r_g)), moments
    w x (I0 w) + m r_g x (w x v), about the body origin."""
    v1, v2 = nu[0:3], nu[3:6]
    rg = ca.DM([p.xg, p.yg, p.zg])
    inertia = ca.DM(np.diag([p.Ixx, p.Iyy, p.Izz]))
    force = p.m * (ca.cross(v2, v1) + ca.cross(v2, ca.cross(v2, rg)))
    moment = ca.cross(v2, inertia @ v2) + p.m * ca.cross(rg, ca.cross(v2, v1))
    return ca.vertcat(force, moment)


def hydrodynamic_forces(nu: Expr, p: VehicleParameters) -> Expr:
    """``-D(nu) nu`` (eq. 9): Prestero's damping and added-mass cross terms, N and N m."""
    u, v, w, pr, q, r = (nu[i] for i in range(6))
    X = p.Xuu * u * ca.fabs(u) + p.Xwq * w * q + p.Xqq * q * q + p.Xvr * v * r + p.Xrr * r * r
    Y = (p.Yvv * v * ca.fabs(v) + p.Yrr * r * ca.fabs(r) + p.Yuv * u * v
         + p.Ywp * w * pr + p.Yur * u * r + p.Ypq * pr * q)
    Z = (p.Zww * w * ca.fabs(w) + p.Zqq * q * ca.fabs(q) + p.Zuw * u * w
         + p.Zuq * u * q + p.Zvp * v * pr + p.Zrp * r * pr)
    K = p.Kpp * pr * ca.fabs(pr)
    M = (p.Mww * w * ca.fabs(w) + p.Mqq * q * ca.fabs(q) + p.Mrp * r * pr
         + p.Muq * u * q + p.Muw * u * w + p.Mvp * v * pr)
    N = (p.Nvv * v * ca.fabs(v) + p.Nrr * r * ca.fabs(r) + p.Nuv * u * v
         + p.Npq * pr * q + p.Nwp * w * pr + p.Nur * u * r)
    return ca.vertcat(X, Y, Z, K, M, N)


def hydrostatics(phi: Expr, theta: Expr, p: VehicleParameters) -> Expr:
    """Restoring vector ``g(eta)`` (eq. 10) as it stands on the left-hand side."""
    W, B = p.W, p.B
    cf, sf, ct, st = ca.cos(phi), ca.sin(phi), ca.cos(theta), ca.sin(theta)
    return ca.vertcat(
        (W - B) * st,
        -(W - B) * ct * sf,
        -(W - B) * ct * cf,
        -(p.yg * W - p.yb * B) * ct * cf + (p.zg * W - p.zb * B) * ct * sf,
        (p.zg * W - p.zb * B) * st + (p.xg * W - p.xb * B) * ct * cf,
        -(p.xg * W - p.xb * B) * ct * sf - (p.yg * W - p.yb * B) * st,
    )


def control_forces(u: Expr, controls: Expr, p: VehicleParameters) -> Expr:
    """Propeller and fin lift ``tau`` (eq. 11); no aileron, so K is K_prop only."""
    rudder, elevator, thrust = controls[0], controls[1], controls[2]
    uu = u * u
    return ca.vertcat(
        thrust,
        p.Yuudr * uu * rudder,
        p.Zuuds * uu * elevator,
        p.K_prop,
        p.Muuds * uu * elevator,
        p.Nuudr * uu * rudder,
    )


def current_in_body(x: Expr, current: CurrentField) -> Expr:
    """``J1^T v_c``: the water's velocity at the vehicle (m/s), in the body frame (3)."""
    rotation = J1(x[3], x[4], x[5])
    return rotation.T @ current.symbolic(x[0:3])


def water_velocity(x: Expr, current: CurrentField) -> Expr:
    """``nu_r = nu - [J1^T v_c; 0]``: the body-frame velocity through the water (6)."""
    if current.is_still:
        return x[6:12]
    return ca.vertcat(x[6:9] - current_in_body(x, current), x[9:12])


def state_derivative(x: Expr, controls: Expr, p: VehicleParameters,
                     current: CurrentField = STILL_WATER) -> Expr:
    """``x_dot = f(x, controls)`` for the 12-state vehicle (eqs. 3-11) in ``current``;
    ``x`` must be a CasADi SX symbol (the current's gradient is taken with respect to it)."""
    phi, theta, psi = x[3], x[4], x[5]
    nu = x[6:12]
    rotation = J1(phi, theta, psi)
    eta1_dot = rotation @ nu[0:3]
    eta2_dot = J2(phi, theta) @ nu[3:6]
    nu_r = water_velocity(x, current)
    tau = (control_forces(nu_r[0], controls, p) + hydrodynamic_forces(nu_r, p)
           - rigid_body_coriolis(nu_r, p) - hydrostatics(phi, theta, p))
    nu_dot = ca.DM(np.linalg.inv(mass_matrix(p))) @ tau
    if not current.is_still:
        v_c = current.symbolic(x[0:3])
        nu_c = rotation.T @ v_c
        nu_c_dot = -ca.cross(nu[3:6], nu_c) + rotation.T @ ca.jacobian(v_c, x[0:3]) @ eta1_dot
        nu_dot = nu_dot + ca.vertcat(nu_c_dot, ca.SX.zeros(3))
    return ca.vertcat(eta1_dot, eta2_dot, nu_dot)


@lru_cache(maxsize=32)
def auv_ode(p: VehicleParameters, current: CurrentField = STILL_WATER) -> ca.Function:
    """The model as a CasADi SX function ``f(x[12], u[3]) -> x_dot[12]``, built once per
    vehicle and current."""
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", NU)
    return ca.Function("auv_ode", [x, u], [state_derivative(x, u, p, current)], ["x", "u"],
                       ["xdot"])
