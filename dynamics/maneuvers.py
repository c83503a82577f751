"""Standard manoeuvres and their figures: turning circles and step responses.

Used by the demo (``rksp demo``), by the physics tests and for the figures
in the README, so all three measure the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rksp.dynamics.autopilot import limit_heading_command
from rksp.dynamics.model import euler_rates
from rksp.dynamics.simulator import ClosedLoopSimulator, Rollout
from rksp.dynamics.state import NX, PHI, PSI, THETA, Q, R, U, Z


def cruise_state(depth: float, speed: float, heading: float = 0.0) -> np.ndarray:
    """Vehicle state at the origin, level, at ``depth`` (m), ``speed`` (m/s), ``heading`` (rad)."""
    x = np.zeros(NX)
    x[Z], x[PSI], x[U] = depth, heading, speed
    return x


def _euler_rates(states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pitch and yaw Euler-angle rates (rad/s) of states (N, 12)
    (:func:`rksp.dynamics.model.euler_rates`)."""
    return euler_rates(states[:, PHI], states[:, THETA], states[:, Q], states[:, R])


def fit_circle(xy: np.ndarray) -> tuple[float, float, float]:
    """Least-squares circle through points (N, 2): centre x, centre y, radius (m)."""
    a = np.column_stack([2 * xy[:, 0], 2 * xy[:, 1], np.ones(len(xy))])
    b = (xy**2).sum(axis=1)
    cx, cy, c = np.linalg.lstsq(a, b, rcond=None)[0]
    return float(cx), float(cy), float(np.sqrt(c + cx**2 + cy**2))


@dataclass(frozen=True)
class TurningCircle:
    """Steady turn: radius (m), surge speed (m/s), yaw rate (rad/s), and the path."""

    radius: float
    speed: float
    yaw_rate: float
    states: np.ndarray


def _steady_turn(states: np.ndarray) -> TurningCircle:
    steady = states[len(states) // 2:]
    _, _, radius = fit_circle(steady[:, :2])
    _, psi_rate = _euler_rates(steady)
    return TurningCircle(radius, float(steady[:, U].mean()), float(psi_rate.mean()), states)


def full_rudder_turn(sim: ClosedLoopSimulator, duration: float = 300.0) -> TurningCircle:
    """Open-loop turn at full rudder (+fin_max), thrust held at the cruise trim."""
    p = sim.params
    n = round(duration / sim.dt)
    thrust = -p.Xuu * p.cruise_speed**2
    controls = np.tile([p.fin_max, 0.0, thrust], (n, 1))
    return _steady_turn(sim.open_loop(cruise_state(30.0, p.cruise_speed), controls))


def autopilot_turn(sim: ClosedLoopSimulator, duration: float = 300.0,
                   chunk: float = 5.0) -> TurningCircle:
    """Turn under the autopilot at the yaw-rate limit: every ``chunk`` seconds the
    heading command is advanced by the largest allowed change (30 deg)."""
    p = sim.params
    s = sim.initial_state(cruise_state(30.0, p.cruise_speed))
    pieces = [s[None, :NX]]
    steps = round(chunk / sim.dt)
    for _ in range(int(duration / chunk)):
        psi_cmd = limit_heading_command(s[PSI], s[PSI] + 2.0, p)
        roll = sim.rollout(s, np.array([psi_cmd, 30.0, p.cruise_speed]), steps)
        pieces.append(roll.states[1:])
        s = roll.final
    return _steady_turn(np.vstack(pieces))


@dataclass(frozen=True)
class StepResponse:
    """Figures of a heading or depth step under the autopilot."""

    rollout: Rollout
    target: float
    step: float
    overshoot: float          # fraction of the step
    settling_time: float      # s, last entry into +-2 % of the step (inf if never)
    max_yaw_rate: float       # rad/s
    max_pitch_rate: float     # rad/s
    max_pitch: float          # rad
    max_fin: float            # rad


def _step_response(roll: Rollout, signal: np.ndarray, start: float, target: float) -> StepResponse:
    step = target - start
    progress = (signal - start) / step
    overshoot = max(0.0, float(progress.max()) - 1.0)
    outside = np.nonzero(np.abs(signal - target) > 0.02 * abs(step))[0]
    if len(outside) == 0:
        settling = 0.0
    elif outside[-1] == len(signal) - 1:
        settling = float("inf")
    else:
        settling = float(roll.t[outside[-1] + 1])
    theta_rate, psi_rate = _euler_rates(roll.states)
    return StepResponse(roll, target, step, overshoot, settling,
                        float(np.abs(psi_rate).max()), float(np.abs(theta_rate).max()),
                        float(np.abs(roll.states[:, THETA]).max()),
                        float(np.abs(roll.controls[:, :2]).max()))


def _settled_start(sim: ClosedLoopSimulator, depth: float) -> np.ndarray:
    p = sim.params
    s = sim.initial_state(cruise_state(depth, p.cruise_speed))
    return sim.rollout(s, np.array([0.0, depth, p.cruise_speed]), int(60.0 / sim.dt)).final


def heading_step(sim: ClosedLoopSimulator, step: float = np.pi / 2,
                 duration: float = 120.0) -> StepResponse:
    """Heading step of ``step`` (rad) from a settled straight run at 30 m."""
    s0 = _settled_start(sim, 30.0)
    ref = np.array([s0[PSI] + step, 30.0, sim.params.cruise_speed])
    roll = sim.rollout(s0, ref, round(duration / sim.dt))
    return _step_response(roll, np.unwrap(roll.states[:, PSI]), float(s0[PSI]), float(ref[0]))


def depth_step(sim: ClosedLoopSimulator, step: float = 20.0,
               duration: float = 150.0) -> StepResponse:
    """Depth step of ``step`` (m, positive = deeper) from a settled run at 30 m."""
    s0 = _settled_start(sim, 30.0)
    target = 30.0 + step
    roll = sim.rollout(s0, np.array([0.0, target, sim.params.cruise_speed]),
                       round(duration / sim.dt))
    return _step_response(roll, roll.states[:, Z], float(s0[Z]), target)


def steady_surge_speed(sim: ClosedLoopSimulator, thrust: float,
                       duration: float = 300.0) -> float:
    """Surge speed (m/s) after ``duration`` s of constant ``thrust`` (N) with zero fins,
    starting from rest at 30 m."""
    n = round(duration / sim.dt)
    controls = np.tile([0.0, 0.0, thrust], (n, 1))
    return float(sim.open_loop(cruise_state(30.0, 0.0), controls)[-1, U])
