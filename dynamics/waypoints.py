"""Waypoint flights compiled whole: line-of-sight guidance that moves on by itself.

A flight through waypoints used to be flown leg by leg, 100 compiled steps at
a time, with the capture test and the bookkeeping in Python: on a 1,430-step
detour of the service bench, 2.2 ms of simulation and 3.7 ms of glue.  Here
the capture test is part of the step: the step flies towards target ``k`` by
line of sight (:func:`dynamics.guidance.line_of_sight`) and moves ``k`` on
when the state it reaches captures the target, so ``FLIGHT_CHUNK`` steps are
one native call whatever legs they span.

Capture (the rule of :class:`rksp.planner.npo.follow.WaypointFollower`): a
target before the last is captured within ``capture`` m horizontally, or once
passed (behind the vehicle's heading) within 3 ``capture`` m; the last target
(a goal) inside its ball of ``radius`` m and, when it has a heading, within
``tolerance`` rad of it.  Once the last is captured ``k`` stays at the number
of targets.  Up to ``MAX_TARGETS`` targets.

Parameters of a flight (``P``): the number of targets, ``capture`` (m), the
goal's ``radius`` (m), its heading (rad), ``tolerance`` (rad) and whether it
has a heading (0/1).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from rksp.dynamics.autopilot import AutopilotGains, wrap_angle
from rksp.dynamics.compiled import NativeFunction, compile_native
from rksp.dynamics.current import CurrentField
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.simulator import NS, closed_loop_step
from rksp.dynamics.state import PSI

MAX_TARGETS = 32
FLIGHT_CHUNK = 250    # control steps per native call
N_PARAMETERS = 6


def waypoint_step(p: VehicleParameters, gains: AutopilotGains, dt: float, substeps: int,
                  current: CurrentField) -> ca.Function:
    """One closed-loop step towards target ``k`` of the table ``W`` (3 x MAX_TARGETS,
    column-major), and the target index after it (module docstring)."""
    s, k = ca.SX.sym("s", NS), ca.SX.sym("k")
    table, params = ca.SX.sym("W", 3 * MAX_TARGETS), ca.SX.sym("P", N_PARAMETERS)
    count, capture, radius, heading, tolerance, has_heading = ca.vertsplit(params)
    current_target = ca.fmin(k, count - 1)
    target = sum(((current_target == j) * table[3 * j:3 * j + 3]
                  for j in range(MAX_TARGETS)), ca.SX.zeros(3))
    step = closed_loop_step(p, gains, dt, substeps, "los", current)
    s_next, applied = step(s, target)
    gap = target - s_next[:3]
    horizontal = ca.sqrt(gap[0] ** 2 + gap[1] ** 2)
    distance = ca.sqrt(ca.sumsqr(gap))
    psi = s_next[PSI]
    passed = gap[0] * ca.cos(psi) + gap[1] * ca.sin(psi) < 0
    waypoint = ca.logic_or(horizontal <= capture,
                           ca.logic_and(passed, distance <= 3 * capture))
    aligned = ca.logic_or(has_heading == 0,
                          ca.fabs(wrap_angle(psi - heading)) <= tolerance)
    goal = ca.logic_and(distance <= radius, aligned)
    captured = ca.if_else(current_target == count - 1, goal, waypoint)
    k_next = k + ca.if_else(k < count, captured, 0)
    return ca.Function("waypoint_step", [s, k, table, params], [s_next, k_next, applied],
                       ["s", "k", "W", "P"], ["s_next", "k_next", "applied"])


@lru_cache(maxsize=8)
def waypoint_flight(p: VehicleParameters, gains: AutopilotGains, dt: float, substeps: int,
                    current: CurrentField) -> NativeFunction | None:
    """``FLIGHT_CHUNK`` steps of :func:`waypoint_step` in one native call (None without a
    C compiler): ``(s0 (19), k0, W, P) -> (states (19 x N), k after each step (1 x N),
    applied controls (3 x N))``."""
    chunk = waypoint_step(p, gains, dt, substeps, current).mapaccum(
        "waypoint_chunk", FLIGHT_CHUNK, 2)
    s0, k0 = ca.MX.sym("s0", NS), ca.MX.sym("k0")
    table, params = ca.MX.sym("W", 3 * MAX_TARGETS), ca.MX.sym("P", N_PARAMETERS)
    states, ks, applied = chunk(s0, k0, ca.repmat(table, 1, FLIGHT_CHUNK),
                                ca.repmat(params, 1, FLIGHT_CHUNK))
    flight = ca.Function(f"waypoint_flight_{FLIGHT_CHUNK}", [s0, k0, table, params],
                         [states, ks, applied], ["s0", "k0", "W", "P"],
                         ["states", "k", "applied"])
    return compile_native(flight)


def target_table(targets: np.ndarray) -> np.ndarray:
    """The targets (n, 3) m as the step's table (3 * MAX_TARGETS,), the last repeated."""
    n = len(targets)
    if not 1 <= n <= MAX_TARGETS:
        raise ValueError(f"a compiled flight takes 1 to {MAX_TARGETS} targets, not {n}")
    padded = np.vstack([targets, np.repeat(targets[-1:], MAX_TARGETS - n, axis=0)])
    return padded.reshape(-1)


def flight_parameters(count: int, capture: float, radius: float, heading: float | None,
                      tolerance: float) -> np.ndarray:
    """The step's parameters ``P`` (module docstring)."""
    return np.array([count, capture, radius, 0.0 if heading is None else heading,
                     tolerance, 0.0 if heading is None else 1.0])
