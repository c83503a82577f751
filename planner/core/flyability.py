"""One flyability check: what every trajectory must satisfy before it leaves the library.

:func:`check_flyable` checks every sample and returns a :class:`FlyabilityReport`, a
value whatever it finds (exceptions only for misuse).  The checks, in report order:

- ``time_step`` > 0; ``bounds``; ``static_clearance`` (exact FCL distances at the
  samples, the checker's swept capsules between them); ``moving_clearance``, each
  moving obstacle predicted at the sample's own time (:func:`space_time_gaps`);
- ``pitch``, and the Euler ``pitch_rate`` and ``yaw_rate`` of the states (eq. 5);
- ``fin``, ``fin_rate``, ``thrust_max``, ``thrust_min``, ``thrust_slew``: the held
  controls, and each one's change from the control before it (for the first
  sample, ``initial_control``) over the step between them;
- ``dynamics_position|attitude|linear_velocity|angular_velocity``: each sample's
  held control, integrated by the model from its state over its own step (RK4,
  sub-steps of at most 0.1 s, the simulators' own), lands on the next state.

Tolerances (:class:`FlyabilityLimits`, all overridable).  The Euler rates may pass
their limits by ``rate_tolerance`` = 5 %, as the NPO certificate and the verifier
allow: the rate loops overshoot their references by a few per cent.  The actuators
clip fins and thrust exactly and the autopilot holds pitch 0.5 deg inside its
limit, so their upper limits get only ``slack`` = 1e-4 (relative) for rounding,
``thrust_min`` none.  Slews (fin rate, thrust slew) may pass by ``slew_tolerance``
= 5 %, as the verifier allows: a change between two held controls is measured
over the step before it, and where pieces of a spliced plan have different steps
(a refined section's 0.098 s beside the simulators' 0.1 s) the actuator that
made the change may have had the longer one.  The thrust slew limit defaults to the
thrust range over the thrust time constant, the first-order lag's steepest rate
(20 N / 0.5 s = 40 N/s on the default vehicle, the verifier's figure): the vehicle
table has none.  Dynamic consistency: 1e-3 m, 1e-4 rad, 1e-3 m/s, 1e-3 rad/s.  On
the refined maze-like plan (15,681 samples) the replay's single RK4 sub-step per
0.1 s differs from sixteen by under 4e-10 m, rad, m/s and rad/s (on a 2,000 s maze
plan, by under 2e-8 m and 6e-7 rad/s), and times written to 1 us move positions by
2e-6 m: the tolerances sit three orders above those errors, and below any real jump.

Speed: 44 ms for the refined maze-like plan's 15,681 samples (on a 2.1 GHz Xeon):
the replay is one compiled CasADi step mapped over all samples; exact FCL
distances are taken at every ``DISTANCE_STRIDE``-th sample and, bounded from those
(a distance is 1-Lipschitz), at the others only where they may be the least or
within the clearance.
"""

from __future__ import annotations

import dataclasses
import math
import operator
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from rksp.dynamics.actuators import thrust_rate_max, trimmed
from rksp.dynamics.compiled import (
    NativeFunction,
    compile_function,
    compile_native,
    in_column_chunks,
)
from rksp.dynamics.current import STILL_WATER, CurrentField
from rksp.dynamics.integrator import rk4
from rksp.dynamics.model import auv_ode, euler_rates
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.state import (
    ATTITUDE,
    ELEVATOR,
    NU,
    NX,
    PHI,
    POSITION,
    RATES,
    RUDDER,
    THETA,
    THRUST,
    VELOCITY,
    Q,
    R,
)
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import GROWTH, MovingObstacle, ValidityChecker, space_time_gaps

#: one call of the compiled replay integrates at most REPLAY_STEP s, in REPLAY_SUBSTEPS
#: RK4 sub-steps (one: the simulators' step; two cost twice as much for errors that were
#: already five orders below the tolerances)
REPLAY_STEP, REPLAY_SUBSTEPS = 0.1, 1
#: most replay calls per step (steps beyond 5 s get sub-steps beyond 0.1 s)
MAX_PIECES = 50
#: every DISTANCE_STRIDE-th sample gets an exact FCL distance, the others when needed
DISTANCE_STRIDE = 8

DEG = math.degrees(1.0)
_HOLDS = {"<=": operator.le, ">=": operator.ge, ">": operator.gt}
_FAILS = {"<=": ">", ">=": "<", ">": "<="}


@dataclass(frozen=True)
class FlyabilityLimits:
    """The limits a flyable trajectory keeps (SI units, in the names) and the tolerances.

    Build it with :meth:`of`; the module docstring says why each tolerance.
    """

    pitch_max_rad: float
    pitch_rate_max_rad_s: float
    yaw_rate_max_rad_s: float
    fin_max_rad: float
    fin_rate_max_rad_s: float
    thrust_min_n: float
    thrust_max_n: float
    thrust_slew_max_n_s: float
    rate_tolerance: float = 0.05             # relative, on the Euler pitch and yaw rates
    slack: float = 1e-4                      # relative, on pitch, fins and thrust
    slew_tolerance: float = 0.05             # relative, on fin rate and thrust slew
    position_tolerance_m: float = 1e-3
    attitude_tolerance_rad: float = 1e-4
    velocity_tolerance_m_s: float = 1e-3
    angular_velocity_tolerance_rad_s: float = 1e-3

    @classmethod
    def of(cls, vehicle: VehicleParameters, **overrides: float) -> FlyabilityLimits:
        """The vehicle's limits (thrust slew: thrust range / ``thrust_tau``), with
        ``overrides`` (field names of this class) replacing some."""
        limits = cls(
            pitch_max_rad=vehicle.pitch_cmd_max, pitch_rate_max_rad_s=vehicle.pitch_rate_max,
            yaw_rate_max_rad_s=vehicle.yaw_rate_max, fin_max_rad=vehicle.fin_max,
            fin_rate_max_rad_s=vehicle.fin_rate_max, thrust_min_n=vehicle.thrust_min,
            thrust_max_n=vehicle.thrust_max,
            thrust_slew_max_n_s=thrust_rate_max(vehicle))
        return dataclasses.replace(limits, **overrides)


@dataclass(frozen=True)
class Check:
    """One check over the samples.

    ``worst`` (None when there is nothing to measure, e.g. no obstacles) and
    ``limit`` are in ``unit``: degrees for angles and their rates, else SI.  A
    sample passes when ``value comparison threshold`` holds; ``threshold`` is
    ``limit`` with its tolerance.  ``first_index`` and ``first_t_s`` (s) name the
    first failing sample (for a step, the sample it ends on), None when it passes.
    """

    name: str
    passed: bool
    worst: float | None
    limit: float
    threshold: float
    unit: str
    comparison: str
    first_index: int | None
    first_t_s: float | None

    @property
    def summary(self) -> str | None:
        """``"pitch 14.2 deg > 12 deg (first at t=312.4 s, sample 3124)"``; None if passed."""
        if self.passed:
            return None
        worst = "nan" if self.worst is None else f"{self.worst:.3g}"
        return (f"{self.name.replace('_', ' ')} {worst} {self.unit}"
                f" {_FAILS[self.comparison]} {self.threshold:.3g} {self.unit}"
                f" (first at t={self.first_t_s:.1f} s, sample {self.first_index})")


@dataclass(frozen=True)
class FlyabilityReport:
    """The verdict: ``passed`` when every check passes; ``reason`` joins the failed
    checks' summaries (None when passed); ``checks`` in a fixed order."""

    passed: bool
    reason: str | None
    checks: tuple[Check, ...]

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of the failed checks."""
        return tuple(c.name for c in self.checks if not c.passed)

    def check(self, name: str) -> Check:
        """The check called ``name`` (``KeyError`` if there is none)."""
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(name)


def _check(name: str, unit: str, values: np.ndarray, limit: float, comparison: str,
           t: np.ndarray, *, tolerance: float = 0.0, offset: int = 0) -> Check:
    """The check of ``values[i]`` (sample ``i + offset``) against ``limit``; an upper
    limit (``"<="``) allows a relative ``tolerance``."""
    values = np.asarray(values, dtype=float)
    threshold = limit * (1.0 + tolerance) if comparison == "<=" else limit
    bad = np.nonzero(~_HOLDS[comparison](values, threshold))[0]
    worst = None
    if values.size:
        extreme = float(values.max() if comparison == "<=" else values.min())
        worst = extreme if math.isfinite(extreme) else None
    first = int(bad[0]) + offset if bad.size else None
    return Check(name, not bad.size, worst, limit, threshold, unit, comparison, first,
                 None if first is None else float(t[first]))


def _row_max(block: np.ndarray) -> np.ndarray:
    """Each row's largest value of a narrow (n, k) block: column by column, which numpy
    does 5-10 times faster than ``max(axis=1)`` over a few columns."""
    return np.maximum.reduce([block[:, i] for i in range(block.shape[1])])


#: steps of one compiled replay call (the last call of a trajectory is padded)
REPLAY_CHUNK = 256


@lru_cache(maxsize=8)
def _replay_step(vehicle: VehicleParameters, current: CurrentField
                 ) -> tuple[ca.Function, NativeFunction | None]:
    """``x_next = RK4(f, x, u, h)`` in ``REPLAY_SUBSTEPS`` sub-steps in ``current``:
    compiled to C when possible, and ``REPLAY_CHUNK`` of them mapped as one native call
    (None without a C compiler)."""
    x, u, h = ca.SX.sym("x", NX), ca.SX.sym("u", NU), ca.SX.sym("h")
    step = ca.Function("flyability_replay", [x, u, h],
                       [rk4(auv_ode(vehicle, current), x, u, h, REPLAY_SUBSTEPS)])
    return compile_function(step)[0], compile_native(step.map(REPLAY_CHUNK))


def warm_up_flyability(vehicle: VehicleParameters, current: CurrentField | None = None
                       ) -> None:
    """Load (compiling once per machine) the replay of ``vehicle`` in ``current`` (still
    water by default)."""
    _replay_step(vehicle, current if current is not None else STILL_WATER)


def _replay(vehicle: VehicleParameters, current: CurrentField,
            trajectory: Trajectory) -> np.ndarray:
    """States (N-1, 12) reached from each sample's state under its held control over
    its step, in ``REPLAY_STEP`` pieces of the longest step: native chunks, or one
    mapped CasADi call per piece without a C compiler."""
    dt = np.diff(trajectory.t)
    x = trajectory.states[:-1].T
    if not dt.size:
        return np.empty((0, NX))
    longest = float(np.abs(dt[np.isfinite(dt)]).max(initial=0.0))
    pieces = min(MAX_PIECES, max(1, math.ceil(longest / REPLAY_STEP - 1e-6)))
    step, chunk = _replay_step(vehicle, current)
    u, h = trajectory.controls[:-1].T, dt / pieces
    if chunk is not None and np.isfinite(h).all():
        for _ in range(pieces):
            x = in_column_chunks(chunk, REPLAY_CHUNK, x, u, h[None, :])
        return x.T
    mapped = step.map(dt.size)
    for _ in range(pieces):
        x = np.asarray(mapped(x, u, h[None, :]))
    return x.T


def _dynamics(vehicle: VehicleParameters, current: CurrentField, trajectory: Trajectory,
              limits: FlyabilityLimits
              ) -> list[Check]:
    defect = _replay(vehicle, current, trajectory) - trajectory.states[1:]
    # attitude defects wrapped into [-pi, pi)
    defect[:, ATTITUDE] = np.remainder(defect[:, ATTITUDE] + math.pi, 2.0 * math.pi) - math.pi
    defect = np.abs(defect, out=defect)
    groups = (("position", POSITION, "m", 1.0, limits.position_tolerance_m),
              ("attitude", ATTITUDE, "deg", DEG, limits.attitude_tolerance_rad),
              ("linear_velocity", VELOCITY, "m/s", 1.0, limits.velocity_tolerance_m_s),
              ("angular_velocity", RATES, "deg/s", DEG, limits.angular_velocity_tolerance_rad_s))
    return [_check(f"dynamics_{name}", unit, scale * _row_max(defect[:, part]),
                   scale * tolerance, "<=", trajectory.t, offset=1)
            for name, part, unit, scale, tolerance in groups]


def _distances(checker: ValidityChecker, positions: np.ndarray, clearance: float
               ) -> np.ndarray:
    """Per sample, the distance (m) to the nearest obstacle: exact wherever it is the
    least or below ``clearance``, elsewhere a lower bound above both (a distance is
    1-Lipschitz: ``d(p) >= d(a) - |p - a|`` from the nearest exact samples ``a``)."""
    n = len(positions)
    anchors = np.unique(np.r_[np.arange(0, n, DISTANCE_STRIDE), n - 1])
    d = np.full(n, np.nan)
    d[anchors] = checker.distances(positions[anchors])
    index = np.arange(n)
    left = anchors[np.searchsorted(anchors, index, side="right") - 1]
    right = anchors[np.searchsorted(anchors, index, side="left")]
    bound = np.maximum(*(d[a] - np.linalg.norm(positions - positions[a], axis=1)
                         for a in (left, right)))
    todo = np.nonzero(np.isnan(d) & (bound < max(float(np.min(d[anchors])), clearance)))[0]
    d[todo] = checker.distances(positions[todo])
    return np.where(np.isnan(d), bound, d)


#: unbounded clearance checkers kept (keyed by their obstacles' identity)
CLEARANCE_CHECKERS = 4
_clearance_checkers: OrderedDict[tuple[float | int, ...],
                                 tuple[tuple[Obstacle, ...], ValidityChecker]] = OrderedDict()


def _clearance_checker(obstacles: Sequence[Obstacle], clearance: float) -> ValidityChecker:
    """An unbounded checker of ``obstacles`` at ``clearance`` (m); the last
    ``CLEARANCE_CHECKERS`` are kept (a re-plan checks several trajectories against one
    set, and the FCL tree of 10,000 obstacles takes about 40 ms to build).  Held with
    their obstacles, so the ids in the key stay theirs."""
    key = (float(clearance), *map(id, obstacles))
    kept = _clearance_checkers.get(key)
    if kept is not None:
        _clearance_checkers.move_to_end(key)
        return kept[1]
    free = np.full(3, np.inf)
    checker = ValidityChecker(obstacles, clearance, -free, free)
    _clearance_checkers[key] = (tuple(obstacles), checker)
    while len(_clearance_checkers) > CLEARANCE_CHECKERS:
        _clearance_checkers.popitem(last=False)
    return checker


def _static(trajectory: Trajectory, obstacles: Sequence[Obstacle], clearance: float) -> Check:
    """Clearance at the samples (exact distances) and between them (swept capsules)."""
    positions = trajectory.states[:, POSITION]
    checker = _clearance_checker(obstacles, clearance)
    check = _check("static_clearance", "m", _distances(checker, positions, clearance),
                   clearance, ">=", trajectory.t)
    prefix = checker.valid_prefix(positions)
    if check.passed and prefix < len(positions):
        check = dataclasses.replace(check, passed=False, first_index=prefix,
                                    first_t_s=float(trajectory.t[prefix]))
    return check


def _geometry(trajectory: Trajectory, problem: PlanningProblem,
              static: Sequence[Obstacle] | None, moving: Sequence[MovingObstacle],
              growth: float) -> list[Check]:
    t, positions = trajectory.t, trajectory.states[:, POSITION]
    checker = problem.checker
    outside = np.maximum(checker.bounds_min - positions, positions - checker.bounds_max)
    gaps = np.min([space_time_gaps(t, positions, mo, growth) for mo in moving]
                  or [np.full(len(t), np.inf)], axis=0)
    obstacles = checker.obstacles if static is None else tuple(static)
    return [_check("time_step", "s", np.diff(t), 0.0, ">", t, offset=1),
            _check("bounds", "m", _row_max(outside), 0.0, "<=", t),
            _static(trajectory, obstacles, checker.clearance),
            _check("moving_clearance", "m", gaps, checker.clearance, ">=", t)]


def _motion(trajectory: Trajectory, limits: FlyabilityLimits) -> list[Check]:
    t, x, rate = trajectory.t, trajectory.states, limits.rate_tolerance
    theta_rate, psi_rate = euler_rates(x[:, PHI], x[:, THETA], x[:, Q], x[:, R])
    return [_check("pitch", "deg", DEG * np.abs(x[:, THETA]), DEG * limits.pitch_max_rad,
                   "<=", t, tolerance=limits.slack),
            _check("pitch_rate", "deg/s", DEG * np.abs(theta_rate),
                   DEG * limits.pitch_rate_max_rad_s, "<=", t, tolerance=rate),
            _check("yaw_rate", "deg/s", DEG * np.abs(psi_rate), DEG * limits.yaw_rate_max_rad_s,
                   "<=", t, tolerance=rate)]


def motion_failures(trajectory: Trajectory, vehicle: VehicleParameters) -> str | None:
    """Why ``trajectory`` fails :func:`check_flyable`'s pitch or Euler rate checks, by
    the vehicle's limits (None when it passes them): those alone, a twentieth of the whole
    check's cost, for a caller that tries candidates and wants the cheap verdict on
    the checks they most often fail first.  A None says nothing about the others."""
    failed = [c.summary for c in _motion(trajectory, FlyabilityLimits.of(vehicle))
              if not c.passed]
    return "; ".join(f for f in failed if f) or None


def _actuators(trajectory: Trajectory, limits: FlyabilityLimits, initial: np.ndarray
               ) -> list[Check]:
    """Amplitudes per sample; slews into each sample from the control before it
    (``initial`` before the first, over the first step)."""
    t, u, slack = trajectory.t, trajectory.controls, limits.slack
    dt = np.diff(t)
    step = np.where(dt > 0.0, dt, np.inf)     # a non-increasing step: time_step's failure
    step = np.r_[step[:1] if step.size else [np.inf], step]
    change = np.abs(np.diff(np.vstack([initial, u]), axis=0)) / step[:, None]
    fins = [RUDDER, ELEVATOR]
    return [_check("fin", "deg", DEG * _row_max(np.abs(u[:, fins])), DEG * limits.fin_max_rad,
                   "<=", t, tolerance=slack),
            _check("fin_rate", "deg/s", DEG * _row_max(change[:, fins]),
                   DEG * limits.fin_rate_max_rad_s, "<=", t, tolerance=limits.slew_tolerance),
            _check("thrust_max", "N", u[:, THRUST], limits.thrust_max_n, "<=", t,
                   tolerance=slack),
            _check("thrust_min", "N", u[:, THRUST], limits.thrust_min_n, ">=", t),
            _check("thrust_slew", "N/s", change[:, THRUST], limits.thrust_slew_max_n_s, "<=", t,
                   tolerance=limits.slew_tolerance)]


def check_flyable(trajectory: Trajectory, problem: PlanningProblem, *,
                  static: Sequence[Obstacle] | None = None,
                  moving: Sequence[MovingObstacle] = (),
                  limits: FlyabilityLimits | None = None,
                  initial_control: np.ndarray | None = None,
                  growth: float = GROWTH) -> FlyabilityReport:
    """Every check of the module docstring on every sample of ``trajectory``.

    Parameters
    ----------
    trajectory : the samples; ``controls[k]`` held over ``[t[k], t[k+1])``.
    problem : its vehicle (model and limits), bounds, clearance (m) and obstacles.
    static : the static obstacles instead of the problem's (e.g. with revealed ones).
    moving : moving obstacles, each predicted at every sample's time.
    limits : instead of ``FlyabilityLimits.of(problem.vehicle)``.
    initial_control : rudder (rad), elevator (rad), thrust (N) acting before ``t[0]``;
        default :func:`rksp.dynamics.actuators.trimmed` at the first state (every plan, re-plan and
        flight starts so); its change to ``controls[0]`` is a slew over the first step.
        Pass ``controls[0]`` to leave that change unchecked.
    growth : uncertainty growth (m/s) of the moving obstacles' predictions.

    Returns
    -------
    FlyabilityReport : passed or not, and why, with every check's figures.

    Raises
    ------
    ValueError
        No samples, or arrays of mismatched shapes (misuse).
    """
    shapes = tuple(np.shape(a) for a in (trajectory.t, trajectory.states, trajectory.controls))
    n = shapes[0][0] if len(shapes[0]) == 1 else 0
    if n < 1 or shapes != ((n,), (n, NX), (n, NU)):
        raise ValueError(f"need t (N,), states (N, {NX}), controls (N, {NU}), N >= 1: {shapes}")
    limits = limits or FlyabilityLimits.of(problem.vehicle)
    if initial_control is None:
        initial_control = trimmed(problem.vehicle, trajectory.states[0], problem.current)
    checks = (*_geometry(trajectory, problem, static, moving, growth),
              *_motion(trajectory, limits),
              *_actuators(trajectory, limits, np.asarray(initial_control, dtype=float)),
              *_dynamics(problem.vehicle, problem.current, trajectory, limits))
    failures = [c.summary for c in checks if not c.passed]
    return FlyabilityReport(not failures, "; ".join(f for f in failures if f) or None, checks)
