"""The objective's part of the OCP: its speed band over time and the energy cost.

``OCPTerms`` are the call's values (a band, the hotel load, a reference
power, a deadline), passed to the built solver as parameters; the functions
build the symbolic rows and cost of :mod:`rksp.planner.npo.ocp` from them.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from rksp.dynamics.current import CurrentField
from rksp.dynamics.model import water_velocity
from rksp.dynamics.state import NX, THRUST, Expr, U
from rksp.planner.core.objective import SPEED_TRANSIENT_S

UNBOUNDED_SPEED = 1.0e3              # m/s, the band's value for "no bound" (finite for IPOPT)


@dataclass(frozen=True)
class OCPTerms:
    """What the objective asks of one solve: the band ``speed_low``..``speed_high`` (m/s
    through the water; +-inf for none) held after the start transient, the hotel load
    ``hotel_w`` (W) and the reference power ``power_ref_w`` (W) of the energy cost, and
    the latest arrival ``arrive_by_s`` (s, None for none)."""

    speed_low: float = -np.inf
    speed_high: float = np.inf
    hotel_w: float = 0.0
    power_ref_w: float = 1.0
    arrive_by_s: float | None = None

    def parameters(self, u_water_start: float) -> np.ndarray:
        """``[speed_low, speed_high, u_r at the start, hotel_w, power_ref_w]``, the band
        finite (:data:`UNBOUNDED_SPEED` for none)."""
        low = max(self.speed_low, -UNBOUNDED_SPEED)
        high = min(self.speed_high, UNBOUNDED_SPEED)
        return np.array([low, high, u_water_start, self.hotel_w, self.power_ref_w])


def surge_through_water(X: Expr, current: CurrentField) -> Expr:
    """The surge speed through the water (m/s) of each column (a vehicle state) of ``X``."""
    if current.is_still:
        return X[U, :]
    x = ca.SX.sym("x", NX)
    surge = ca.Function("surge_water", [x], [water_velocity(x, current)[0]])
    return surge.map(X.size2())(X)


def sample_times(nodes: int, substeps: int) -> np.ndarray:
    """Times of the rate-checked samples (the nodes, then the RK4 sub-steps interval by
    interval) in units of the interval length ``T / N``."""
    n, m = nodes, substeps
    inner = (np.arange(n)[:, None] + np.arange(1, m)[None, :] / m).ravel()
    return np.concatenate([np.arange(n + 1.0), inner])


def speed_envelope(nodes: int, substeps: int, T: Expr, terms: Expr) -> tuple[Expr, Expr]:
    """The speed band (``terms``: :meth:`OCPTerms.parameters`) at the rate-checked
    samples, widened at the start to take in the start speed and closing on the band
    with time constant ``SPEED_TRANSIENT_S``."""
    low, high, u0 = terms[0], terms[1], terms[2]
    t = ca.DM(sample_times(nodes, substeps)).T * (T / nodes) / SPEED_TRANSIENT_S
    fade = (1.0 + t) * ca.exp(-t)
    return low - ca.fmax(0.0, low - u0) * fade, high + ca.fmax(0.0, u0 - high) * fade


def energy_cost(Z: Expr, T: Expr, nodes: int, current: CurrentField, terms: Expr) -> Expr:
    """The energy (J) over the reference power (W), in s: thrust times surge through the
    water, trapezoidal over the nodes of ``Z`` (vehicle states over actuators), plus the
    hotel load times ``T``."""
    power = Z[NX + THRUST, :] * surge_through_water(Z[:NX, :], current)
    propulsive = (T / nodes) * (ca.sum2(power) - 0.5 * (power[0] + power[-1]))
    return (propulsive + terms[3] * T) / terms[4]
