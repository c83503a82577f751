"""Steer (Algorithm 2): fly the closed-loop vehicle from a vertex towards a sample.

The autopilot is commanded towards ``q_rand``: heading = bearing to the
sample, limited to +-30 deg from the current heading (Table 1); depth =
the sample's depth, kept ``depth_margin`` inside the bounds; speed = the
cruise speed.  The rollout stops once the vehicle is ``step`` metres
(Euclidean, from the vertex) away, or is cut ``backoff`` seconds before it
would pass the pitch limit or the Euler pitch or yaw rate limits (by the
flyability check's tolerance): from the problem's start no edge comes near
them, but a local tree of LRK grown from a hard turn (a fallback) used to
give edges that the flyability check then rejected.  Every state of the edge is simulated,
so the edge is flyable by construction.  A goal may also require a heading
(within a tolerance), and edges may be checked against moving obstacles in
space-time (the vertex's absolute time plus the edge's own), as LRK's local
trees do.  An edge that would leave the free
space is cut ``backoff`` seconds before the first violation and kept if it
still covers ``min_fraction`` of the step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rksp.dynamics.autopilot import limit_heading_command
from rksp.dynamics.model import euler_rates
from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.dynamics.state import PHI, PSI, THETA, Q, R
from rksp.planner.core.flyability import FlyabilityLimits
from rksp.planner.core.problem import Goal
from rksp.planner.rkp.motion import MotionValidator
from rksp.planner.rkp.tree import Edge


@dataclass(frozen=True)
class SteerResult:
    """The grown edge (or None when nothing usable remained) and whether it
    entered the goal ball (the edge then ends at its first state inside)."""

    edge: Edge | None
    reached_goal: bool


class Steer:
    """Closed-loop steer function over one simulator, one motion validator and a goal.

    Parameters
    ----------
    step : the paper's Delta q (m), the Euclidean length of a full edge.
    depth_margin : m the depth command keeps inside the bounds.
    backoff : s an edge is cut before its first violation.
    min_fraction : share of the step a cut edge must still cover to be kept.
    """

    def __init__(self, sim: ClosedLoopSimulator, motion: MotionValidator, step: float,
                 goal: Goal, depth_margin: float = 2.0, backoff: float = 3.0,
                 min_fraction: float = 0.25) -> None:
        self.sim = sim
        self.motion = motion
        self.step = step
        self.goal = goal
        checker = motion.checker
        self.speed = sim.params.cruise_speed
        self.n_steps = math.ceil(1.1 * step / (self.speed * sim.dt))
        self.backoff_steps = round(backoff / sim.dt)
        self.min_fraction = min_fraction
        self.limits = FlyabilityLimits.of(sim.params)
        low, high = checker.bounds_min[2] + depth_margin, checker.bounds_max[2] - depth_margin
        self.depth_range = (low, max(low, high))

    def _first_beyond_limits(self, states: np.ndarray) -> int | None:
        """The first of ``states`` (N, 12) beyond the pitch limit, or beyond the Euler
        pitch or yaw rate limit by more than the flyability check's tolerance (None when
        none is)."""
        limits = self.limits
        theta_rate, psi_rate = euler_rates(states[:, PHI], states[:, THETA], states[:, Q],
                                           states[:, R])
        allowed = 1.0 + limits.rate_tolerance
        beyond = ((np.abs(states[:, THETA]) > self.sim.params.pitch_cmd_max)
                  | (np.abs(theta_rate) > allowed * limits.pitch_rate_max_rad_s)
                  | (np.abs(psi_rate) > allowed * limits.yaw_rate_max_rad_s))
        first = np.flatnonzero(beyond)
        return int(first[0]) if len(first) else None

    def reference(self, closed_loop: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Autopilot reference ``[psi_cmd, z_cmd, u_cmd]`` from a state towards ``target``."""
        delta = target[:2] - closed_loop[:2]
        bearing = math.atan2(delta[1], delta[0])
        psi_cmd = limit_heading_command(float(closed_loop[PSI]), bearing, self.sim.params)
        z_cmd = float(np.clip(target[2], *self.depth_range))
        return np.array([psi_cmd, z_cmd, self.speed])

    def __call__(self, closed_loop: np.ndarray, target: np.ndarray,
                 t_start: float = 0.0) -> SteerResult:
        """Grow an edge from ``closed_loop`` towards ``target``; ``t_start`` (s) is the
        vertex's absolute time, against which moving obstacles are predicted."""
        roll = self.sim.rollout(closed_loop, self.reference(closed_loop, target), self.n_steps)
        positions = roll.states[:, :3]
        travelled = np.linalg.norm(positions - positions[0], axis=1)
        beyond = np.nonzero(travelled >= self.step)[0]
        end = int(beyond[0]) if len(beyond) else self.n_steps
        steep = self._first_beyond_limits(roll.states[:end + 1])
        if steep is not None:
            end = steep - 1 - self.backoff_steps
        if end >= 1 and (valid := self.motion.static_prefix(positions[:end + 1])) < end + 1:
            end = valid - 1 - self.backoff_steps
        if end >= 1:
            meet = self.motion.first_moving_conflict(t_start + roll.t[:end + 1],
                                                     positions[:end + 1])
            if meet is not None:
                end = meet - 1 - self.backoff_steps
        if end < 1 or travelled[end] < self.min_fraction * min(self.step, travelled.max()):
            return SteerResult(None, False)
        inside = np.nonzero(self.goal.reached(roll.states[:end + 1]))[0]
        reached = len(inside) > 0
        if reached:
            end = max(int(inside[0]), 1)
        edge = Edge(roll.states[:end + 1], roll.controls[:end], roll.closed_loop[end].copy())
        return SteerResult(edge, reached)
