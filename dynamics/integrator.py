"""Explicit Runge-Kutta integration of the symbolic model."""

from __future__ import annotations

import casadi as ca

from rksp.dynamics.state import Expr


def rk4(f: ca.Function, x: Expr, u: Expr, dt: float | Expr, substeps: int = 1) -> Expr:
    """Advance ``x_dot = f(x, u)`` by ``dt`` (s) with ``substeps`` classical RK4 steps.

    The control ``u`` is held constant over ``dt`` (zero-order hold), as the
    trajectory format prescribes between samples.
    """
    if substeps < 1:
        raise ValueError("substeps must be >= 1")
    h = dt / substeps
    for _ in range(substeps):
        k1 = f(x, u)
        k2 = f(x + 0.5 * h * k1, u)
        k3 = f(x + 0.5 * h * k2, u)
        k4 = f(x + h * k3, u)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x
