"""Every planner's output judged by the same rule: the project's flyability check.

- rksp's plans and the closed-loop peers' paths are trajectories of our vehicle (every
  sample the compiled closed-loop step's): checked as they are, with
  :func:`rksp.planner.core.flyability.check_flyable` (clearance by exact distances and
  swept capsules, bounds, pitch, Euler rates, fins, thrust and their slews, dynamic
  consistency of every sample).
- The kinematic peers' paths are not: the reduced model has no actuators, no sway, no
  lag, and turns on the spot at its full rate.  Judging them against their own model's
  limits would pass them by construction.  Instead our vehicle flies them: the
  closed-loop 6-DOF vehicle under its autopilot, with line-of-sight guidance through
  the path's points every :data:`SPACING` m and on into the goal ball
  (:class:`rksp.planner.npo.follow.WaypointFollower`, the follower NPO prunes with), and
  that flight is checked.  A kinematic path counts only if our vehicle can fly it within
  the clearance: where the vehicle cannot keep to it (it turns wider, lags in depth),
  the run fails, and the report says why.

Moving obstacles are not among the obstacles checked (no planner is told of them: the
``dynamic`` scenario's known obstacles are the static ones, as for RKP).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.harness.peers import PeerResult
from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.planner.core.energy import in_water
from rksp.planner.core.flyability import FlyabilityReport, check_flyable
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import ValidityChecker
from rksp.planner.npo.follow import WaypointFollower

#: m between the points of a kinematic path our vehicle flies through
SPACING = 20.0


@dataclass(frozen=True)
class Verdict:
    """The trajectory judged (None when there was none to fly), its flyability report, and
    why it does not count (None when it does)."""

    trajectory: Trajectory | None
    report: FlyabilityReport | None
    reason: str | None

    @property
    def verified(self) -> bool:
        """True when there is a trajectory and it passed every check."""
        return self.report is not None and self.report.passed


def judge(trajectory: Trajectory, problem: PlanningProblem) -> Verdict:
    """The flyability check of ``trajectory`` against the problem's known obstacles."""
    report = check_flyable(trajectory, problem)
    return Verdict(trajectory, report, None if report.passed else report.reason)


def closed_loop_trajectory(result: PeerResult, problem: PlanningProblem) -> Trajectory:
    """The closed-loop peer's samples as a trajectory: the vehicle states, and as each
    sample's held control the actuator positions the step reached (the simulator's
    layout: ``applied`` over ``[t_k, t_k+1)`` is the actuator state at ``t_k+1``)."""
    states = result.states[:, :12]
    actuators = result.states[:, 12:15]
    controls = np.vstack([actuators[1:], actuators[-1:]])
    t = result.dt * np.arange(len(states))
    return in_water(Trajectory(t, states, controls), problem.current)


def resample(positions: np.ndarray, spacing: float) -> np.ndarray:
    """Points along a polyline (K, 3) every ``spacing`` m of arc, the first left out."""
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    marks = np.arange(spacing, arc[-1], spacing)
    return np.column_stack([np.interp(marks, arc, positions[:, a]) for a in range(3)])


def fly_kinematic(result: PeerResult, problem: PlanningProblem) -> Verdict:
    """Our vehicle flies the kinematic path (module docstring); the flight is judged."""
    sc = problem.scenario
    los = ClosedLoopSimulator(problem.vehicle, guidance="los", current=problem.current)
    anywhere = ValidityChecker([], 0.0, np.full(3, -1e9), np.full(3, 1e9))
    follower = WaypointFollower(los, anywhere, problem.goal)
    positions = result.states[:, :3]
    path_s = result.dt * (len(positions) - 1)
    flight = follower.fly(los.initial_state(problem.start_state),
                          resample(positions, SPACING), round(3 * path_s / los.dt) + 600)
    if flight is None:
        return Verdict(None, None, "our vehicle could not follow the kinematic path"
                       f" (a point {SPACING:g} m apart was not reached in time)")
    t = los.dt * np.arange(len(flight.states))
    controls = np.vstack([flight.controls, flight.controls[-1:]])
    trajectory = in_water(Trajectory(t, flight.states, controls), sc.current)
    return judge(trajectory, problem)
