"""Re-planning from where the vehicle really is: its measured state at the call.

A vehicle reports its measured 12-state with a re-plan call.  Close to its
plan (every figure within :data:`TOLERANCE`), the vehicle's own tracker
absorbs the difference and the plan stands as it is.  Further off, the plan
is *re-anchored*: the vehicle is brought back onto it from the measured
state the way LRK joins its local sections
(:meth:`rksp.planner.lrk.sections.SectionBuilder.rejoin`: tracked back by the
LQR tracker, or first brought onto the path by the rate-limited autopilot,
or the plan re-flown through its points; whichever first keeps every flight
limit), the actuators where the plan had them.  LRK checks and repairs the
re-anchored plan against the call's obstacle update as usual.

When the tracker cannot bring the vehicle back, LRK plans from the measured
state straight to the goal (its local kinodynamic planning, as after a
fallback).  The measured state is taken at the plan's last sample at or
before the call's time (samples are 0.1-0.5 s apart).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from rksp.dynamics.state import NX
from rksp.dynamics.tracking import FineStepper
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.flyability import check_flyable
from rksp.planner.core.outcome import Rejection, ReplanStatus
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.lrk.replanner import Replanner
from rksp.planner.lrk.update import (
    MethodAttempt,
    ObstacleUpdate,
    ReplanMethod,
    ReplanResult,
    updated_obstacles,
)

#: how far (m, rad, m/s, rad/s) a measured state may be from the plan's and the
#: plan still stand: position, attitude (each angle), body velocity, body rates
TOLERANCE = {"position_m": 1.0, "attitude_rad": np.deg2rad(2.0), "velocity_mps": 0.1,
             "rates_radps": np.deg2rad(0.5)}
JOIN_ERROR_M = 1.0   # the re-anchored flight is back on the plan within this


@dataclass(frozen=True)
class Deviation:
    """How far the measured state is from the plan's at the call: position (m), the
    largest attitude angle (rad), body velocity (m/s) and rates (rad/s)."""

    position_m: float
    attitude_rad: float
    velocity_mps: float
    rates_radps: float

    @property
    def within_tolerance(self) -> bool:
        """The plan stands as it is."""
        return all(getattr(self, name) <= limit for name, limit in TOLERANCE.items())


@dataclass(frozen=True)
class Reanchored:
    """The plan flown from the measured state: the new trajectory, the deviation it
    started from, and when it was back on the old plan (s after the call)."""

    trajectory: Trajectory
    deviation: Deviation
    rejoined_after_s: float


def deviation(plan: Trajectory, index: int, measured: np.ndarray) -> Deviation:
    """The measured state's distance from the plan's sample ``index``."""
    x = plan.states[index]
    angles = np.angle(np.exp(1j * (measured[3:6] - x[3:6])))     # wrapped to (-pi, pi]
    return Deviation(float(np.linalg.norm(measured[:3] - x[:3])), float(np.abs(angles).max()),
                     float(np.linalg.norm(measured[6:9] - x[6:9])),
                     float(np.linalg.norm(measured[9:12] - x[9:12])))


def reanchor(replanner: Replanner, plan: Trajectory, t_now: float, measured: np.ndarray,
             update: ObstacleUpdate) -> Reanchored | Deviation | Rejection:
    """The plan from the measured state ``measured`` (12,) at ``t_now`` s: its
    :class:`Deviation` when within tolerance (the plan stands), the plan brought back
    from there (LRK's join: tracked back, or first brought onto the path by the
    rate-limited autopilot, or re-flown; flyable over what is new), or why not."""
    if measured.shape != (NX,) or not np.all(np.isfinite(measured)):
        raise ValueError(f"a measured state is {NX} finite numbers, got {measured.shape}")
    i = min(max(int(np.searchsorted(plan.t, t_now, side="right")) - 1, 0), len(plan.t) - 2)
    off = deviation(plan, i, measured)
    if off.within_tolerance:
        return off
    problem = replanner.problem
    held = plan.controls[i - 1] if i > 0 else plan.controls[0]
    step = float(plan.t[i + 1] - plan.t[i])
    first = FineStepper(problem.vehicle, problem.current)(measured, held, step)
    # the join is built on the plan from the measured sample on (the jump to where the
    # vehicle is lies before it), then the plan's history is put back in front
    rest = Trajectory(plan.t[i:], plan.states[i:], plan.controls[i:])
    base = Trajectory(rest.t, np.vstack([measured, rest.states[1:]]), rest.controls)
    section = Trajectory(rest.t[:2], np.vstack([measured, first]), np.vstack([held, held]))
    static = updated_obstacles(problem.scenario.obstacles, update)
    joined = replanner.sections.rejoin(base, 0, section, rest, 1, static, update.moving)
    if isinstance(joined, Rejection):
        return Rejection(f"the vehicle is {off.position_m:.1f} m from its plan and cannot be"
                         f" brought back onto it: {joined.reason}", None, "state")
    whole = Trajectory(np.concatenate([plan.t[:i], joined.t]),
                       np.vstack([plan.states[:i], joined.states]),
                       np.vstack([plan.controls[:i], joined.controls]))
    gaps = np.linalg.norm(joined.states[:, None, :3] - rest.states[None, :, :3], axis=2)
    back = np.nonzero(gaps.min(axis=1) <= JOIN_ERROR_M)[0]
    rejoined = float(joined.t[back[0]] - t_now) if len(back) else float(joined.t[-1] - t_now)
    return Reanchored(whole, off, round(rejoined, 3))


def replan_from_measured(replanner: Replanner, plan: Trajectory, version: int, t_now: float,
                         update: ObstacleUpdate, measured: np.ndarray,
                         deadline: Deadline | None = None) -> ReplanResult:
    """:meth:`Replanner.replan` from the vehicle's measured state (see the module
    docstring): the plan as it stands when the state is within tolerance, else the
    re-anchored plan (checked, and repaired against ``update``), else a plan from the
    measured state to the goal."""
    anchored = reanchor(replanner, plan, t_now, measured, update)
    if isinstance(anchored, Deviation):
        return replanner.replan(plan, version, t_now, update, deadline)
    if isinstance(anchored, Rejection):
        stub = _measured_stub(plan, t_now, measured)
        return replanner.replan(stub, version, t_now, update, deadline)
    result = replanner.replan(anchored.trajectory, version, t_now, update, deadline)
    if result.status is not ReplanStatus.STILL_VALID:
        return result
    # nothing in the way: the re-anchored plan is a new version all the same, checked
    tr = result.trajectory
    i = max(int(np.searchsorted(tr.t, t_now, side="right")) - 1, 0)
    ahead = Trajectory(tr.t[i:], tr.states[i:], tr.controls[i:])
    report = check_flyable(ahead, replanner.problem,
                           initial_control=tr.controls[i - 1] if i > 0 else None)
    attempt = MethodAttempt(ReplanMethod.TRACK_BACK, report.passed,
                            f"{anchored.deviation.position_m:.1f} m off the plan, back on it"
                            f" after {anchored.rejoined_after_s:g} s")
    status = ReplanStatus.REPLANNED if report.passed else ReplanStatus.NO_SAFE_REPLAN
    return dataclasses.replace(result, status=status, version=version + 1,
                               method=ReplanMethod.TRACK_BACK, tried=(attempt,),
                               stats=dataclasses.replace(result.stats, flyability=report))


def _measured_stub(plan: Trajectory, t_now: float, measured: np.ndarray) -> Trajectory:
    """A two-sample plan holding the measured state, from which LRK plans to the goal."""
    i = min(max(int(np.searchsorted(plan.t, t_now, side="right")) - 1, 0), len(plan.t) - 2)
    step = float(plan.t[i + 1] - plan.t[i])
    held = plan.controls[i - 1] if i > 0 else plan.controls[0]
    return Trajectory(np.array([t_now, t_now + step]), np.vstack([measured, measured]),
                      np.vstack([held, held]))
