"""The safe fallback when no method repairs a conflict: candidate manoeuvres, flown and checked.

Each candidate is a closed-loop rollout of ``FALLBACK_TIME`` s from the
vehicle's state now, under the autopilot (so the pitch and rate limits hold
as in every other edge): turn 90 deg away from the conflict, or 90 deg the
other way, or hold the heading, each slowing to steerage speed; climb or
dive ``FALLBACK_DEPTH`` m (kept inside the bounds) holding the heading; and
stop the propeller, holding heading and depth.  Every candidate is checked
against the static obstacles and the bounds (the FCL checker, with
clearance) and, at each sample's own time, against the moving obstacles.

The manoeuvre returned is the clear one that keeps farthest from every
obstacle (its smallest distance, sampled every ``CLEARANCE_STRIDE``
samples), among those that keep the pitch and rate limits if any clear one
does (``within_limits`` says whether it does); when none is clear, the one
whose first conflict comes latest, and the outcome says so (``clear``
false, with its time to conflict): the vehicle is never told a manoeuvre is
safe that is not.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rksp.dynamics.model import euler_rates
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.dynamics.state import PHI, PSI, THETA, Q, R, Z
from rksp.planner.core.flyability import FlyabilityLimits
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import MovingObstacle, ValidityChecker, space_time_gaps
from rksp.planner.lrk.update import FallbackFigures, FallbackManoeuvre

FALLBACK_SPEED = 0.5     # m/s, slow steerage speed of the turning and holding manoeuvres
FALLBACK_TIME = 60.0     # s of fallback manoeuvre flown and returned
FALLBACK_DEPTH = 10.0    # m of the climb and the dive
DEPTH_MARGIN = 2.0       # m the climb and the dive stay inside the depth bounds
CLEARANCE_STRIDE = 10    # samples between the distance probes of a clear candidate


def candidate_references(x: np.ndarray, away: float, low_z: float, high_z: float
                         ) -> list[tuple[FallbackManoeuvre, np.ndarray]]:
    """Autopilot references ``[psi_cmd, z_cmd, u_cmd]`` of the candidates from state ``x``;
    ``away`` is the sign of a turn away from the conflict (-1 or +1)."""
    psi, z = float(x[PSI]), float(x[Z])
    climb = float(np.clip(z - FALLBACK_DEPTH, low_z + DEPTH_MARGIN, high_z - DEPTH_MARGIN))
    dive = float(np.clip(z + FALLBACK_DEPTH, low_z + DEPTH_MARGIN, high_z - DEPTH_MARGIN))
    return [
        (FallbackManoeuvre.TURN_AWAY, np.array([psi + away * np.pi / 2, z, FALLBACK_SPEED])),
        (FallbackManoeuvre.TURN_OTHER_WAY,
         np.array([psi - away * np.pi / 2, z, FALLBACK_SPEED])),
        (FallbackManoeuvre.SLOW_AHEAD, np.array([psi, z, FALLBACK_SPEED])),
        (FallbackManoeuvre.CLIMB, np.array([psi, climb, FALLBACK_SPEED])),
        (FallbackManoeuvre.DIVE, np.array([psi, dive, FALLBACK_SPEED])),
        (FallbackManoeuvre.STOP, np.array([psi, z, 0.0])),
    ]


def first_conflict_index(t: np.ndarray, positions: np.ndarray, checker: ValidityChecker,
                         moving: Sequence[MovingObstacle]) -> int | None:
    """The first sample (times ``t`` s, positions (N, 3) m) that is out of bounds, within
    clearance of a static obstacle or, at its time, of a moving one; None when clear."""
    first = checker.valid_prefix(positions)
    hits = [first] if first < len(positions) else []
    for mo in moving:
        close = np.nonzero(space_time_gaps(t, positions, mo) < checker.clearance)[0]
        if len(close):
            hits.append(int(close[0]))
    return min(hits) if hits else None


def smallest_distance(t: np.ndarray, positions: np.ndarray, checker: ValidityChecker,
                      moving: Sequence[MovingObstacle]) -> float | None:
    """Smallest distance (m) to any obstacle surface, static or moving at the sample's
    time, over every ``CLEARANCE_STRIDE``-th sample (None with no obstacles)."""
    probes = np.arange(0, len(t), CLEARANCE_STRIDE)
    distances = checker.distances(positions[probes]).tolist() if checker.obstacles else []
    distances += [float(space_time_gaps(t[probes], positions[probes], mo).min())
                  for mo in moving]
    return round(min(distances), 3) if distances else None


def within_limits(states: np.ndarray, p: VehicleParameters) -> bool:
    """Whether flown ``states`` (N, 12) keep the pitch limit and the Euler pitch and yaw
    rate limits, the rates with the flyability check's tolerance."""
    theta_rate, psi_rate = euler_rates(states[:, PHI], states[:, THETA], states[:, Q],
                                       states[:, R])
    tolerance = 1.0 + FlyabilityLimits.of(p).rate_tolerance
    return bool(np.abs(states[:, THETA]).max() <= p.pitch_cmd_max * (1.0 + 1e-4)
                and np.abs(theta_rate).max() <= tolerance * p.pitch_rate_max
                and np.abs(psi_rate).max() <= tolerance * p.yaw_rate_max)


def safest_fallback(sim: ClosedLoopSimulator, root: np.ndarray, t_now: float, away: float,
                    checker: ValidityChecker, moving: Sequence[MovingObstacle]
                    ) -> tuple[Trajectory, FallbackFigures]:
    """Fly every candidate from the closed-loop state ``root`` (19) at ``t_now`` (s) and
    return the safest (see the module docstring) as a piece starting at time 0, with its
    figures."""
    steps = round(FALLBACK_TIME / sim.dt)
    low_z, high_z = float(checker.bounds_min[Z]), float(checker.bounds_max[Z])
    flown = []
    for manoeuvre, reference in candidate_references(root, away, low_z, high_z):
        roll = sim.rollout(root, reference, steps)
        t = t_now + roll.t
        conflict = first_conflict_index(t, roll.states[:, :3], checker, moving)
        flown.append((manoeuvre, roll, t, conflict, within_limits(roll.states, sim.params)))
    clear = [c for c in flown if c[3] is None]
    # among the clear ones, those that keep the flight limits come first
    kept = [c for c in clear if c[4]] or clear
    if kept:
        scored = [(smallest_distance(t, roll.states[:, :3], checker, moving), m, roll, keeps)
                  for m, roll, t, _, keeps in kept]
        distance, manoeuvre, roll, keeps = max(
            scored, key=lambda s: np.inf if s[0] is None else s[0])
        figures = FallbackFigures(manoeuvre, True, None, distance, len(clear), len(flown),
                                  keeps)
    else:
        latest = max(range(len(flown)), key=lambda i: flown[i][3] or 0)
        manoeuvre, roll, _, conflict, keeps = flown[latest]
        figures = FallbackFigures(manoeuvre, False, round(float(roll.t[conflict or 0]), 2),
                                  None, 0, len(flown), keeps)
    controls = np.vstack([roll.controls, roll.controls[-1:]])
    return Trajectory(roll.t, roll.states, controls), figures
