"""The refinement's certificate: fly the optimised plan in simulation at a fine step.

The vehicle is open-loop unstable (README), so replaying the optimised
controls alone diverges from any plan within a minute, whatever its
quality.  The certificate therefore flies the optimised controls as
feed-forward plus a fixed LQR feedback on the deviation from the
optimised trajectory, expressed in the path frame (position error rotated
by the reference heading), applied through the actuator model of
:mod:`rksp.dynamics.actuators` (lags, slew and range: ``drive_actuators``).
The gain comes from the discrete Riccati equation of the model linearised
at straight, level cruise.  The flown samples (states and the actuator
positions the model reached) are the refined trajectory.

The reference between shooting nodes is the model integrated from each node
under that interval's actuator ramp (the OCP's actuators are linear in time
between nodes), at the same fine step.

Both run compiled: the reference of every interval at once, a fine step of
``FINE_COLUMNS`` intervals per native call, and the tracked flight in the
tracking rollout's chunks (:func:`track_reference`'s).  Flown one fine step
at a time in Python they took 1.3-1.9 s of a maze-like plan's 10-12 s on
this machine (15,680 steps); the flight is the same to 1e-9 m
(``tests/dynamics/test_tracking.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from rksp.dynamics.actuators import drive_actuators
from rksp.dynamics.compiled import NativeFunction, compile_native, in_column_chunks
from rksp.dynamics.current import STILL_WATER, CurrentField
from rksp.dynamics.integrator import rk4
from rksp.dynamics.model import auv_ode
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.state import NU, NX, PSI

#: RK4 sub-steps of one fine step
FINE_SUBSTEPS = 2
#: states one native call of the mapped fine step takes (the certificate's reference)
FINE_COLUMNS = 64
#: LQR weights: position (1/m^2), attitude (1/rad^2), velocity, rates; fins, thrust
Q_DIAG = (1.0, 1.0, 1.0, 50.0, 50.0, 50.0, 5.0, 5.0, 5.0, 50.0, 50.0, 50.0)
R_DIAG = (200.0, 200.0, 0.01)


@lru_cache(maxsize=8)
def _fine_step(p: VehicleParameters, current: CurrentField
               ) -> tuple[ca.Function, NativeFunction | None]:
    x, u, h = ca.SX.sym("x", NX), ca.SX.sym("u", NU), ca.SX.sym("h")
    f = ca.Function("fine_step", [x, u, h], [rk4(auv_ode(p, current), x, u, h, FINE_SUBSTEPS)])
    return f, compile_native(f)


@lru_cache(maxsize=8)
def _fine_columns(p: VehicleParameters, current: CurrentField) -> NativeFunction | None:
    """The fine step of ``FINE_COLUMNS`` states at once, compiled (None without a compiler)."""
    return compile_native(_fine_step(p, current)[0].map(FINE_COLUMNS))


class FineStepper:
    """``x_next = RK4(f, x, u, h)`` with ``FINE_SUBSTEPS`` sub-steps in ``current``,
    compiled when possible."""

    def __init__(self, p: VehicleParameters, current: CurrentField = STILL_WATER) -> None:
        self._symbolic, self._native = _fine_step(p, current)
        self._p, self._current = p, current

    def __call__(self, x: np.ndarray, u: np.ndarray, h: float) -> np.ndarray:
        if self._native is not None:
            return self._native(x, u, np.array([h]))[0].ravel()
        return np.asarray(self._symbolic(x, u, h)).ravel()

    def columns(self, x: np.ndarray, u: np.ndarray, h: float) -> np.ndarray:
        """One step of every column of ``x`` (12, n) under ``u`` (3, n) over ``h`` s: the
        same step, ``FINE_COLUMNS`` columns a native call (the last call padded)."""
        native = _fine_columns(self._p, self._current) if self._native is not None else None
        if native is None:
            return np.asarray(self._symbolic.map(x.shape[1])(x, u, h))
        return in_column_chunks(native, FINE_COLUMNS, x, u, np.full((1, x.shape[1]), h))


@lru_cache(maxsize=8)
def lqr_gain(p: VehicleParameters, h: float) -> np.ndarray:
    """Discrete LQR gain K (3 x 12) at straight, level cruise for step ``h`` (s), in still
    water (a current moves the operating point, barely the error dynamics)."""
    x, u = ca.SX.sym("x", NX), ca.SX.sym("u", NU)
    step = rk4(auv_ode(p), x, u, h, FINE_SUBSTEPS)
    jac = ca.Function("cruise_linearisation", [x, u], [ca.jacobian(step, x), ca.jacobian(step, u)])
    x0 = np.zeros(NX)
    x0[6] = p.cruise_speed
    u0 = np.array([0.0, 0.0, -p.Xuu * p.cruise_speed**2])
    a, b = (np.asarray(m) for m in jac(x0, u0))
    q, r = np.diag(Q_DIAG), np.diag(R_DIAG)
    pm = q.copy()
    for _ in range(5000):
        k = np.linalg.solve(r + b.T @ pm @ b, b.T @ pm @ a)
        nxt = q + a.T @ pm @ (a - b @ k)
        if np.max(np.abs(nxt - pm)) < 1e-9 * max(1.0, np.max(np.abs(pm))):
            pm = nxt
            break
        pm = nxt
    return np.linalg.solve(r + b.T @ pm @ b, b.T @ pm @ a)


def path_frame_error(x: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Deviation of ``x`` from ``ref``, position rotated into the reference heading."""
    e = x - ref
    c, s = math.cos(ref[PSI]), math.sin(ref[PSI])
    e[0], e[1] = c * e[0] + s * e[1], -s * e[0] + c * e[1]
    e[PSI] = math.atan2(math.sin(e[PSI]), math.cos(e[PSI]))
    return e


@dataclass(frozen=True)
class TrackedFlight:
    """The certificate run: fine samples of the flown and reference trajectories."""

    t: np.ndarray
    states: np.ndarray        # flown (M+1, 12)
    controls: np.ndarray      # applied (M, 3)
    reference: np.ndarray     # optimised, re-integrated per interval (M+1, 12)
    max_defect: float         # m-scale state mismatch at the shooting nodes (inf-norm)


def tracked_control(p: VehicleParameters, gain: np.ndarray, x: np.ndarray,
                    reference: np.ndarray, feed_forward: np.ndarray, previous: np.ndarray,
                    slew_step: float) -> np.ndarray:
    """The tracker's control at state ``x``: ``feed_forward`` minus the LQR ``gain`` on the
    path-frame deviation from ``reference``, as the actuators, at ``previous``, reach it
    in ``slew_step`` s (:func:`rksp.dynamics.actuators.drive_actuators`: lags, slew and
    range)."""
    desired = feed_forward - gain @ path_frame_error(x, reference)
    return np.asarray(drive_actuators(np.asarray(previous, dtype=float), desired, slew_step, p))


def track(p: VehicleParameters, nodes: np.ndarray, actuators: np.ndarray, T: float,
          u_start: np.ndarray, max_fine_step: float = 0.1,
          current: CurrentField = STILL_WATER) -> TrackedFlight:
    """Fly the OCP solution (nodes (N+1, 12), actuators at the nodes (N+1, 3), ramped
    linearly between them, final time T) in ``current`` with feed-forward plus LQR
    feedback; see the module docstring.  A fine step's feed-forward is the ramp at its
    middle."""
    n = len(nodes) - 1
    h = T / n
    m = max(1, math.ceil(h / max_fine_step - 1e-9))
    step = h / m
    stepper = FineStepper(p, current)
    gain = lqr_gain(p, round(step, 6))
    fraction = (np.arange(m) + 0.5) / m
    ramp = (actuators[:-1, None, :] + fraction[None, :, None]
            * np.diff(actuators, axis=0)[:, None, :]).reshape(n * m, -1)
    # every interval's reference at once: column k flies from node k under its ramp
    ends = nodes[:-1].T.copy()
    per_step = ramp.reshape(n, m, -1)
    between = np.empty((n, m, NX))
    for j in range(m):
        ends = stepper.columns(ends, per_step[:, j].T, step)
        between[:, j] = ends.T
    defect = float(np.max(np.abs(between[:, -1] - nodes[1:]))) if n else 0.0
    ref = np.vstack([nodes[:1], between.reshape(n * m, NX)])
    steps = np.full((n * m, 1), step)
    block = np.hstack([ramp, ref[:-1], steps, steps,
                       np.repeat(gain.reshape(1, -1, order="F"), n * m, axis=0)])
    flown, applied = _tracked(p, current, nodes[0], np.asarray(u_start, dtype=float), block)
    t = step * np.arange(n * m + 1)
    return TrackedFlight(t, flown, applied, ref, defect)


#: control steps per call of the compiled tracking rollout
TRACK_CHUNK = 100


@lru_cache(maxsize=8)
def _tracking_rollout(p: VehicleParameters, current: CurrentField
                      ) -> tuple[ca.Function, NativeFunction | None]:
    """``TRACK_CHUNK`` steps of feed-forward plus LQR tracking, as one function of
    ``([x; u_prev] (15), [u_ff; x_ref; h; h_slew; vec(K)] (53 x n))`` giving
    ``[x_next; u_applied]`` (15 x n); the step ``h`` (s), the step ``h_slew`` (s) the
    change from the previous control is limited over, and the gain ``K`` are per step."""
    x, previous = ca.SX.sym("x", NX), ca.SX.sym("u_prev", NU)
    feed_forward, ref = ca.SX.sym("u_ff", NU), ca.SX.sym("x_ref", NX)
    h, h_slew, gain = ca.SX.sym("h"), ca.SX.sym("h_slew"), ca.SX.sym("K", NU, NX)
    e = x - ref
    c, s = ca.cos(ref[PSI]), ca.sin(ref[PSI])
    rotated = ca.vertcat(c * e[0] + s * e[1], -s * e[0] + c * e[1], e[2:PSI],
                         ca.atan2(ca.sin(e[PSI]), ca.cos(e[PSI])), e[PSI + 1:])
    u = drive_actuators(previous, feed_forward - gain @ rotated, h_slew, p)
    x_next = rk4(auv_ode(p, current), x, u, h, FINE_SUBSTEPS)
    per_step = ca.vertcat(feed_forward, ref, h, h_slew, gain.reshape((-1, 1)))
    step = ca.Function("track_step", [ca.vertcat(x, previous), per_step],
                       [ca.vertcat(x_next, u)])
    roll = step.mapaccum("track_rollout", TRACK_CHUNK)
    return roll, compile_native(roll)


def track_reference(p: VehicleParameters, x0: np.ndarray, u_prev: np.ndarray,
                    t: np.ndarray, states: np.ndarray, controls: np.ndarray,
                    previous_step: float = np.inf, current: CurrentField = STILL_WATER
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Fly a reference (sample times ``t`` (N,) s, ``states`` (N, 12), ``controls`` (N, 3)
    held over each step) from ``x0`` with the LQR tracker (gain of the step rounded to
    0.01 s), the actuators at ``u_prev``, held for ``previous_step`` s, before the first
    step: flown states (N, 12), applied controls (N-1, 3).  A change of control is held
    to the slew limits over the shorter of the steps either side of it; the vehicle
    flies in ``current``."""
    steps = np.diff(t)
    n = len(steps)
    rounded, which = np.unique(np.round(steps, 2), return_inverse=True)
    gains = np.array([lqr_gain(p, float(h)).reshape(-1, order="F") for h in rounded])
    slew_steps = np.minimum(steps, np.concatenate([[previous_step], steps[:-1]]))
    block = np.hstack([controls[:n], states[:n], steps[:, None], slew_steps[:, None],
                       gains[which]])
    return _tracked(p, current, x0, u_prev, block)


def _tracked(p: VehicleParameters, current: CurrentField, x0: np.ndarray,
             u_prev: np.ndarray, block: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The tracking rollout (:func:`_tracking_rollout`) over the rows of ``block`` (n, 53:
    feed-forward, reference state, step, slew step, the gain column-major), from ``x0``
    with the actuators at ``u_prev``, in compiled chunks of ``TRACK_CHUNK`` steps (the
    last padded, its extra steps dropped): flown states (n + 1, 12), applied (n, 3)."""
    symbolic, native = _tracking_rollout(p, current)
    n = len(block)
    chunks = -(-n // TRACK_CHUNK)
    block = np.vstack([block, np.repeat(block[-1:], chunks * TRACK_CHUNK - n, axis=0)])
    carry = np.concatenate([x0, u_prev])
    out = []
    for k in range(chunks):
        inputs = block[k * TRACK_CHUNK:(k + 1) * TRACK_CHUNK].T
        result = native(carry, inputs)[0] if native is not None else np.asarray(
            symbolic(carry, inputs))
        out.append(result.T)
        carry = result[:, -1]
    flown = np.vstack(out)[:n]
    return np.vstack([x0[None, :], flown[:, :NX]]), flown[:, NX:]


def warm_up_tracker(p: VehicleParameters, h: float, current: CurrentField = STILL_WATER) -> None:
    """Compile (or load) the tracker in ``current`` and compute the gain of step ``h`` (s)
    ahead of the first time-critical call."""
    _tracking_rollout(p, current)
    lqr_gain(p, round(h, 2))
