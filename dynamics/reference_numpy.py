"""An independent plain-numpy evaluation of the same 6-DOF equations.

Written separately from :mod:`dynamics.model` (matrix form of eq. 8
instead of cross products, ``numpy.linalg.solve`` instead of a
pre-inverted mass matrix, its own M and J assembly), it serves two jobs:
the oracle of the model-agreement test, and the plain-numpy baseline of
``bench/dynamics.py``.  The planner never uses it.
"""

from __future__ import annotations

import numpy as np

from rksp.dynamics.parameters import VehicleParameters


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def kinematics_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """6x6 ``J(eta)`` of eq. (3): block-diagonal J1 (eq. 4), J2 (eq. 5)."""
    c, s = np.cos, np.sin
    j1 = np.array([
        [c(psi) * c(theta), -s(psi) * c(phi) + c(psi) * s(theta) * s(phi),
         s(psi) * s(phi) + c(psi) * s(theta) * c(phi)],
        [s(psi) * c(theta), c(psi) * c(phi) + s(psi) * s(theta) * s(phi),
         -c(psi) * s(phi) + s(psi) * s(theta) * c(phi)],
        [-s(theta), c(theta) * s(phi), c(theta) * c(phi)],
    ])
    j2 = np.array([
        [1.0, s(phi) * np.tan(theta), c(phi) * np.tan(theta)],
        [0.0, c(phi), -s(phi)],
        [0.0, s(phi) / c(theta), c(phi) / c(theta)],
    ])
    j = np.zeros((6, 6))
    j[:3, :3], j[3:, 3:] = j1, j2
    return j


def mass_matrix(p: VehicleParameters) -> np.ndarray:
    """``M = M_RB + M_A`` of eq. (7) from its blocks."""
    rg = np.array([p.xg, p.yg, p.zg])
    m_rb = np.zeros((6, 6))
    m_rb[:3, :3] = p.m * np.eye(3)
    m_rb[:3, 3:] = -p.m * _skew(rg)
    m_rb[3:, :3] = p.m * _skew(rg)
    m_rb[3:, 3:] = np.diag([p.Ixx, p.Iyy, p.Izz])
    m_a = -np.array([
        [p.Xudot, 0, 0, 0, 0, 0],
        [0, p.Yvdot, 0, 0, 0, p.Yrdot],
        [0, 0, p.Zwdot, 0, p.Zqdot, 0],
        [0, 0, 0, p.Kpdot, 0, 0],
        [0, 0, p.Mwdot, 0, p.Mqdot, 0],
        [0, p.Nvdot, 0, 0, 0, p.Nrdot],
    ], dtype=float)
    return m_rb + m_a


def coriolis_matrix(nu: np.ndarray, p: VehicleParameters) -> np.ndarray:
    """Rigid-body ``C_RB(nu)`` of eq. (8) in Fossen's matrix form."""
    u, v, w, pr, q, r = nu
    m, xg, yg, zg = p.m, p.xg, p.yg, p.zg
    ixx, iyy, izz = p.Ixx, p.Iyy, p.Izz
    return np.array([
        [0, 0, 0, m * (yg * q + zg * r), -m * (xg * q - w), -m * (xg * r + v)],
        [0, 0, 0, -m * (yg * pr + w), m * (zg * r + xg * pr), -m * (yg * r - u)],
        [0, 0, 0, -m * (zg * pr - v), -m * (zg * q + u), m * (xg * pr + yg * q)],
        [-m * (yg * q + zg * r), m * (yg * pr + w), m * (zg * pr - v), 0, izz * r, -iyy * q],
        [m * (xg * q - w), -m * (zg * r + xg * pr), m * (zg * q + u), -izz * r, 0, ixx * pr],
        [m * (xg * r + v), m * (yg * r - u), -m * (xg * pr + yg * q), iyy * q, -ixx * pr, 0],
    ], dtype=float)


def damping(nu: np.ndarray, p: VehicleParameters) -> np.ndarray:
    """Hydrodynamic force vector of eq. (9) as it acts on the vehicle (right-hand side)."""
    u, v, w, pr, q, r = nu
    au, av, aw, ap, aq, ar = np.abs(nu)
    return np.array([
        p.Xuu * u * au + p.Xwq * w * q + p.Xqq * q**2 + p.Xvr * v * r + p.Xrr * r**2,
        p.Yvv * v * av + p.Yrr * r * ar + p.Yuv * u * v + p.Ywp * w * pr + p.Yur * u * r
        + p.Ypq * pr * q,
        p.Zww * w * aw + p.Zqq * q * aq + p.Zuw * u * w + p.Zuq * u * q + p.Zvp * v * pr
        + p.Zrp * r * pr,
        p.Kpp * pr * ap,
        p.Mww * w * aw + p.Mqq * q * aq + p.Mrp * r * pr + p.Muq * u * q + p.Muw * u * w
        + p.Mvp * v * pr,
        p.Nvv * v * av + p.Nrr * r * ar + p.Nuv * u * v + p.Npq * pr * q + p.Nwp * w * pr
        + p.Nur * u * r,
    ])


def restoring(phi: float, theta: float, p: VehicleParameters) -> np.ndarray:
    """Hydrostatic vector ``g(eta)`` of eq. (10) (left-hand side)."""
    weight, buoy = p.m * p.g, p.B
    fg = weight * np.array([-np.sin(theta), np.cos(theta) * np.sin(phi),
                            np.cos(theta) * np.cos(phi)])
    fb = -buoy * fg / weight
    rg, rb = np.array([p.xg, p.yg, p.zg]), np.array([p.xb, p.yb, p.zb])
    return -np.concatenate([fg + fb, np.cross(rg, fg) + np.cross(rb, fb)])


def propulsion(u: float, controls: np.ndarray, p: VehicleParameters) -> np.ndarray:
    """Propeller and fin forces of eq. (11)."""
    rudder, elevator, thrust = controls
    return np.array([thrust, p.Yuudr * u**2 * rudder, p.Zuuds * u**2 * elevator,
                     p.K_prop, p.Muuds * u**2 * elevator, p.Nuudr * u**2 * rudder])


def state_derivative(x: np.ndarray, controls: np.ndarray, p: VehicleParameters) -> np.ndarray:
    """``x_dot`` for the 12-state vehicle, evaluated with plain numpy."""
    eta, nu = x[:6], x[6:]
    rhs = (propulsion(nu[0], controls, p) + damping(nu, p)
           - coriolis_matrix(nu, p) @ nu - restoring(eta[3], eta[4], p))
    nu_dot = np.linalg.solve(mass_matrix(p), rhs)
    return np.concatenate([kinematics_matrix(*eta[3:6]) @ nu, nu_dot])


def rk4_step(x: np.ndarray, controls: np.ndarray, dt: float, p: VehicleParameters) -> np.ndarray:
    """One classical RK4 step of length ``dt`` (s) with controls held."""
    k1 = state_derivative(x, controls, p)
    k2 = state_derivative(x + 0.5 * dt * k1, controls, p)
    k3 = state_derivative(x + 0.5 * dt * k2, controls, p)
    k4 = state_derivative(x + dt * k3, controls, p)
    return x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
