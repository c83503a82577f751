"""Fly the closed-loop vehicle through a list of waypoints (line-of-sight guidance).

A leg flies towards its waypoint until the vehicle is within ``capture``
metres or has passed it (its along-track distance turns negative); the last
leg flies to the goal centre until the goal ball is entered.  Every state
is simulated, so a flight is flyable by construction; it is valid when the
validity checker accepts every leg and no state exceeds the pitch limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rksp.dynamics.compiled import C_BACKEND, NativeFunction
from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.dynamics.state import THETA
from rksp.dynamics.waypoints import (
    FLIGHT_CHUNK,
    MAX_TARGETS,
    flight_parameters,
    target_table,
    waypoint_flight,
)
from rksp.planner.core.problem import Goal
from rksp.planner.core.validity import ValidityChecker


@dataclass(frozen=True)
class Flight:
    """A flown path: ``states`` (N+1, 12), ``controls`` (N, 3), the closed-loop
    state at each waypoint capture (``captures[i]`` for waypoint i) and the
    sample index of each capture (``capture_index``)."""

    states: np.ndarray
    controls: np.ndarray
    captures: tuple[np.ndarray, ...]
    capture_index: tuple[int, ...]

    @property
    def steps(self) -> int:
        """Number of control steps."""
        return len(self.controls)


#: control steps per rollout call of a leg (one compiled rollout length)
CHUNK = 100
#: the last leg into a goal with a heading (a detour's end on the plan it left) gets
#: this many times the straight flight's time plus ``HEADING_LEG_SLACK`` s: one that
#: captured never took more than 1.11 times that time (the service bench's rounds,
#: bench.detour, bench.lrk: 112 legs), one that did not circled the goal for the
#: whole turn-around limit (about 110 s, ~10 ms of simulation a flight)
HEADING_LEG_STRETCH = 2.0
HEADING_LEG_SLACK = 15.0    # s


class WaypointFollower:
    """Flies waypoint lists with a line-of-sight simulator (``guidance="los"``)."""

    def __init__(self, sim: ClosedLoopSimulator, checker: ValidityChecker, goal: Goal, *,
                 capture: float = 8.0, leg_margin: float = 1.6) -> None:
        """``goal``: the last leg flies to its centre until it is reached; ``capture`` (m):
        a waypoint is captured this near (horizontally); ``leg_margin``: factor on a
        leg's step limit."""
        if sim.guidance != "los":
            raise ValueError("WaypointFollower needs a simulator with guidance='los'")
        self.sim = sim
        self.checker = checker
        self.goal = goal
        self.capture = capture
        self.leg_margin = leg_margin
        self.pitch_max = sim.params.pitch_cmd_max

    def _leg_limit(self, start: np.ndarray, target: np.ndarray, final: bool = False) -> int:
        """Most control steps a leg may take: a turn-around plus the distance, with margin;
        for the last leg into a goal with a heading, ``HEADING_LEG_STRETCH`` times the
        distance's time plus ``HEADING_LEG_SLACK`` s, if less (see those)."""
        distance = float(np.linalg.norm(target - start[:3]))
        straight = distance / self.sim.params.cruise_speed
        seconds = self.leg_margin * (math.pi / self.sim.params.yaw_rate_max + straight)
        if final and self.goal.heading is not None:
            seconds = min(seconds, HEADING_LEG_STRETCH * straight + HEADING_LEG_SLACK)
        return math.ceil(seconds / self.sim.dt)

    def _captured(self, states: np.ndarray, target: np.ndarray, final: bool) -> np.ndarray:
        if final:
            return self.goal.reached(states)
        positions = states[:, :3]
        to_target = target - positions
        heading = np.column_stack([np.cos(states[:, 5]), np.sin(states[:, 5])])
        passed = (to_target[:, :2] * heading).sum(axis=1) < 0.0
        near = np.linalg.norm(to_target[:, :2], axis=1) <= self.capture
        return near | (passed & (np.linalg.norm(to_target, axis=1) <= 3 * self.capture))

    def fly_leg(self, s0: np.ndarray, target: np.ndarray, final: bool, max_steps: int
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """One leg in chunks of ``CHUNK`` steps: (states, controls, closed-loop state at
        capture), or None if it does not capture within its limit or ``max_steps``, or
        becomes invalid."""
        limit = min(self._leg_limit(s0, target, final), max_steps)
        states, controls = [s0[None, :12]], []
        s, taken = s0, 0
        while taken < limit:
            roll = self.sim.rollout(s, target, CHUNK)
            done = np.nonzero(self._captured(roll.states[1:], target, final))[0]
            end = int(done[0]) + 1 if len(done) else CHUNK
            piece = roll.states[:end + 1]
            if np.abs(piece[:, THETA]).max() > self.pitch_max:
                return None
            if self.checker.valid_prefix(piece[:, :3]) < end + 1:
                return None
            states.append(piece[1:])
            controls.append(roll.controls[:end])
            s, taken = roll.closed_loop[end], taken + end
            if len(done):
                return np.vstack(states), np.vstack(controls), s
        return None

    def fly(self, s0: np.ndarray, waypoints: np.ndarray,
            max_steps: int | None = None) -> Flight | None:
        """Fly ``waypoints`` (K, 3) then into the goal ball; None if any leg fails or
        the flight would take more than ``max_steps`` control steps.  Flown whole in
        compiled chunks (:mod:`rksp.dynamics.waypoints`) where the simulator is compiled
        and there are at most ``MAX_TARGETS`` targets, else leg by leg; the same rules
        either way (a leg gets at most its :meth:`_leg_limit` of steps)."""
        budget = max_steps if max_steps is not None else 10**9
        targets = np.vstack([np.reshape(waypoints, (-1, 3)), self.goal.position[None, :]])
        native = (waypoint_flight(self.sim.params, self.sim.gains, self.sim.dt,
                                  self.sim.substeps, self.sim.current)
                  if self.sim.backend == C_BACKEND and len(targets) <= MAX_TARGETS else None)
        if native is not None:
            return self._fly_compiled(native, s0, targets, budget)
        return self._fly_legs(s0, waypoints, budget)

    def _fly_compiled(self, native: NativeFunction, s0: np.ndarray, targets: np.ndarray,
                      budget: int) -> Flight | None:
        """:meth:`fly` in chunks of ``FLIGHT_CHUNK`` compiled steps, each checked (pitch,
        validity, the current leg's limit) before the next is flown."""
        n = len(targets)
        table = target_table(targets)
        params = flight_parameters(n, self.capture, self.goal.radius, self.goal.heading,
                                   self.goal.heading_tolerance)
        states, controls = [s0[None, :12]], []
        captures: list[np.ndarray] = []
        indices: list[int] = []
        s, k, count, leg_start = s0, 0, 0, 0
        limit = min(self._leg_limit(s0, targets[0], n == 1), budget)
        while limit > 0:
            flown, ks, applied = native(s, np.array([float(k)]), table, params)
            flown, ks = flown.T, np.rint(ks.ravel()).astype(int)
            done = np.nonzero(ks >= n)[0]
            end = int(done[0]) + 1 if len(done) else FLIGHT_CHUNK
            piece = np.vstack([s[None, :12], flown[:end, :12]])
            if np.abs(piece[:, THETA]).max() > self.pitch_max:
                return None
            if self.checker.valid_prefix(piece[:, :3]) < end + 1:
                return None
            for j in np.nonzero(np.diff(np.r_[k, ks[:end]]) > 0)[0]:
                at = count + int(j) + 1
                if at - leg_start > limit:
                    return None
                captures.append(flown[j])
                indices.append(at)
                if ks[j] < n:
                    leg_start = at
                    limit = min(self._leg_limit(flown[j], targets[ks[j]], ks[j] == n - 1),
                                budget - at)
            states.append(flown[:end, :12])
            controls.append(applied.T[:end])
            count += end
            if len(done):
                return Flight(np.vstack(states), np.vstack(controls), tuple(captures),
                              tuple(indices))
            if count - leg_start >= limit:
                return None
            s, k = flown[end - 1], int(ks[end - 1])
        return None

    def _fly_legs(self, s0: np.ndarray, waypoints: np.ndarray, budget: int) -> Flight | None:
        """:meth:`fly` leg by leg (:meth:`fly_leg`)."""
        states, controls = [s0[None, :12]], []
        captures, indices = [], []
        s, count = s0, 0
        targets = [*list(waypoints), self.goal.position]
        for i, target in enumerate(targets):
            leg = self.fly_leg(s, np.asarray(target, dtype=float), i == len(targets) - 1,
                               budget - count)
            if leg is None:
                return None
            leg_states, leg_controls, s = leg
            states.append(leg_states[1:])
            controls.append(leg_controls)
            count += len(leg_controls)
            captures.append(s)
            indices.append(count)
        return Flight(np.vstack(states), np.vstack(controls), tuple(captures), tuple(indices))
