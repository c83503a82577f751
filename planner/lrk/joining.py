"""The small geometry of splicing: flown pieces, the join tolerances, rejoin points.

:class:`rksp.planner.lrk.sections.SectionBuilder` splices re-planned
sections into a plan with these: a flown piece as a trajectory, the state
error relative to the tolerances within which a tracked flight is back on
the old plan, the side to turn away from a conflict, and the old plan's
points a vehicle can fly to directly.
"""

from __future__ import annotations

import numpy as np

from rksp.dynamics.state import PSI
from rksp.planner.core.trajectory import Trajectory

JOIN_POSITION = 0.05     # m: back on the old plan (with JOIN_ANGLE, JOIN_SPEED)
JOIN_ANGLE = 0.005       # rad
JOIN_SPEED = 0.01        # m/s, and rad/s for the rates
REJOIN_AHEAD = 60.0      # m: nearer rejoin points are dropped (two turning radii)


def piece(states: np.ndarray, controls: np.ndarray, dt: float) -> Trajectory:
    """A flown piece (states (n+1, 12), controls (n, 3), step ``dt`` s) as a trajectory
    (its last control repeated)."""
    return Trajectory(dt * np.arange(len(states)), states, np.vstack([controls, controls[-1:]]))


def join_error(flown: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Per sample, the largest state error relative to the join tolerances (<= 1: joined)."""
    e = flown - reference
    e[:, 3:6] = np.arctan2(np.sin(e[:, 3:6]), np.cos(e[:, 3:6]))
    scale = np.array([JOIN_POSITION] * 3 + [JOIN_ANGLE] * 3 + [JOIN_SPEED] * 6)
    return np.abs(e / scale).max(axis=1)


def turn_away_sign(plan: Trajectory, now: int, towards: int) -> float:
    """+1 when the sample ``towards`` lies to the left of the heading at ``now``, else -1
    (the sign of a turn away from it is then negative)."""
    x = plan.states[now]
    delta = plan.states[towards, :2] - x[:2]
    return float(np.sign(np.sin(np.arctan2(delta[1], delta[0]) - x[PSI])) or 1.0)


def reachable_tail(points: np.ndarray, state: np.ndarray,
                   ahead: float = REJOIN_AHEAD) -> np.ndarray:
    """Drop leading points the vehicle cannot fly to directly: nearer than ``ahead`` m
    or more than 90 deg off its heading."""
    for i, point in enumerate(points):
        delta = point[:2] - state[:2]
        off = np.arctan2(delta[1], delta[0]) - state[PSI]
        ahead_of = abs(np.arctan2(np.sin(off), np.cos(off))) <= np.pi / 2
        if np.linalg.norm(delta) >= ahead and ahead_of:
            return points[i:]
    return points[len(points):]
