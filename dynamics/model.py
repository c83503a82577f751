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
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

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


def state_derivative(x: Expr, controls: Expr, p: VehicleParameters) -> Expr:
    """``x_dot = f(x, controls)`` for the 12-state vehicle (eqs. 3-11)."""
    phi, theta, psi = x[3], x[4], x[5]
    nu = x[6:12]
    eta1_dot = J1(phi, theta, psi) @ nu[0:3]
    eta2_dot = J2(phi, theta) @ nu[3:6]
    tau = (control_forces(nu[0], controls, p) + hydrodynamic_forces(nu, p)
           - rigid_body_coriolis(nu, p) - hydrostatics(phi, theta, p))
    nu_dot = ca.DM(np.linalg.inv(mass_matrix(p))) @ tau
    return ca.vertcat(eta1_dot, eta2_dot, nu_dot)


@lru_cache(maxsize=32)
def auv_ode(p: VehicleParameters) -> ca.Function:
    """The model as a CasADi SX function ``f(x[12], u[3]) -> x_dot[12]``, built once per vehicle."""
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", NU)
    return ca.Function("auv_ode", [x, u], [state_derivative(x, u, p)], ["x", "u"], ["xdot"])
