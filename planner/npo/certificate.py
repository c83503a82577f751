"""The refinement's certificate: the optimised plan, flown, must keep every limit.

The optimum of the OCP holds its limits at the shooting nodes only.  The
certificate flies it at a fine step (:func:`rksp.dynamics.tracking.track`:
feed-forward plus LQR feedback) and accepts it only if the flight

- stays within ``TRACKING_TOLERANCE`` m of the optimised states;
- keeps pitch within the limit and the pitch and yaw Euler-angle rates
  within ``RATE_TOLERANCE`` times theirs (eq. 5,
  :func:`rksp.dynamics.model.euler_rates`);
- keeps clearance and bounds (the validity checker);
- ends in the goal.

Its figures are reported whether it passes or not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rksp.dynamics.model import euler_rates
from rksp.dynamics.state import PHI, POSITION, THETA, Q, R
from rksp.dynamics.tracking import TrackedFlight
from rksp.planner.core.problem import PlanningProblem

TRACKING_TOLERANCE = 2.0     # m, flown vs optimised position
RATE_TOLERANCE = 1.05        # x the 3 deg/s limits


@dataclass(frozen=True)
class CertificateFigures:
    """What the certificate measured on the flown plan (units in the names)."""

    max_tracking_deviation_m: float
    max_dynamics_defect: float        # inf-norm state mismatch at the shooting nodes
    min_clearance_m: float | None     # None without obstacles
    max_pitch_deg: float
    max_pitch_rate_deg_s: float
    max_yaw_rate_deg_s: float
    max_fin_rate_deg_s: float
    max_constraint_violation: float   # rad or rad/s beyond the pitch and rate limits


@dataclass(frozen=True)
class Certificate:
    """The verdict: ``reason`` it fails (None when it passes) and the figures."""

    reason: str | None
    figures: CertificateFigures

    @property
    def passed(self) -> bool:
        """True when no limit is broken."""
        return self.reason is None


def _measure(problem: PlanningProblem, flight: TrackedFlight
             ) -> tuple[float, float, CertificateFigures]:
    """The largest tracking deviation (m) and limit violation (rad, rad/s), unrounded,
    and the rounded figures."""
    p, states = problem.vehicle, flight.states
    deviation = float(np.linalg.norm(states[:, POSITION] - flight.reference[:, POSITION],
                                     axis=1).max())
    theta_rate, psi_rate = euler_rates(states[:, PHI], states[:, THETA], states[:, Q],
                                       states[:, R])
    checker = problem.checker
    clearance = (float(checker.distances(states[:, POSITION]).min()) if checker.obstacles
                 else None)
    fin_rate = np.abs(np.diff(flight.controls[:, :2], axis=0)).max() / (flight.t[1] - flight.t[0])
    pitch = float(np.abs(states[:, THETA]).max())
    violation = max(0.0, pitch - p.pitch_cmd_max,
                    float(np.abs(theta_rate).max()) - RATE_TOLERANCE * p.pitch_rate_max,
                    float(np.abs(psi_rate).max()) - RATE_TOLERANCE * p.yaw_rate_max)
    figures = CertificateFigures(
        max_tracking_deviation_m=round(deviation, 4),
        max_dynamics_defect=float(f"{flight.max_defect:.3g}"),
        min_clearance_m=None if clearance is None else round(float(clearance), 3),
        max_pitch_deg=round(math.degrees(pitch), 3),
        max_pitch_rate_deg_s=round(math.degrees(np.abs(theta_rate).max()), 3),
        max_yaw_rate_deg_s=round(math.degrees(np.abs(psi_rate).max()), 3),
        max_fin_rate_deg_s=round(math.degrees(fin_rate), 3),
        max_constraint_violation=float(f"{violation:.3g}"))
    return deviation, violation, figures


def certify(problem: PlanningProblem, flight: TrackedFlight) -> Certificate:
    """The certificate of the tracked ``flight`` of an optimised plan for ``problem``."""
    deviation, violation, figures = _measure(problem, flight)
    positions = flight.states[:, POSITION]
    if deviation > TRACKING_TOLERANCE:
        reason = f"tracking deviation {deviation:.2f} m exceeds {TRACKING_TOLERANCE} m"
    elif violation > 0.0:
        reason = "pitch or rate limit exceeded when flown"
    elif problem.checker.valid_prefix(positions) < len(positions):
        reason = "flown path violates clearance or bounds"
    elif not problem.goal.contains(positions[-1]):
        reason = "flown path ends outside the goal ball"
    else:
        reason = None
    return Certificate(reason, figures)
