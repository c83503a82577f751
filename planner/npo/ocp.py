"""The NPO refinement: a direct-multiple-shooting OCP solved by IPOPT.

    minimise    J + w_rate * sum |h r_fins,k|^2 / fin_max^2 + w_fin * sum |a_fins,k|^2 / fin_max^2,
                J = T (time), or J = (sum_k h (F u_r)_k,k+1 + P_hotel T) / P_ref (energy:
                thrust F times surge through the water u_r, trapezoidal over the nodes,
                plus the hotel load; P_ref the power at the planning speed, so J is in s)
    over        X = [x_0 .. x_N] (12 x (N+1)) vehicle states,
                A = [a_0 .. a_N] (3 x (N+1)) actuator positions (rudder, elevator rad; thrust N),
                R = [r_0 .. r_{N-1}] (3 x N) actuator rates (rad/s, rad/s, N/s), T (s)
    subject to  (x_0, a_0) = (x_start, a_start)                     (initial_state)
                (x, a)_{k+1} = RK4(f_a, (x, a)_k, r_k, T/N)         (dynamics_gaps; f_a = (f(x, a),
                                                                    r), f = dynamics.model: the
                                                                    actuators ramp linearly)
                |theta_dot_j| <= 0.95 * 3 deg/s                     (pitch_rate; eq. 5, j: the
                |psi_dot_j| <= 0.95 * 3 deg/s                       (yaw_rate;  nodes, then the
                |theta_j| <= pitch_cmd_max - 0.5 deg                (pitch_between; RK4 sub-steps
                                                                    between the nodes)
                u_r,j >= lo - max(0, lo - u_r,0) fade(t_j)          (speed_above; nodes and
                u_r,j <= hi + max(0, u_r,0 - hi) fade(t_j)          speed_below; sub-steps: the
                                                                    objective's band after a start
                                                                    transient, fade(t) = (1 + t/tau)
                                                                    exp(-t/tau), tau = 4 s; only
                                                                    for objectives with a band)
                n_ks . p_k - d_ks T >= b_ks                         (clearance: the half-spaces of
                                                                    rksp.planner.npo.corridor;
                                                                    d_ks != 0: a moving obstacle's)
                |p_N - goal|^2 <= (goal_radius - m)^2               (goal; m = min(1 m, r/2))
    and bounds  |r_fins| <= fin_rate_max, |r_thrust| <= thrust_rate_max     (actuator slew)
                |a_fins| <= fin_max, thrust_min <= a_thrust <= thrust_max   (actuator range)
                |theta_k| <= pitch_cmd_max - 0.5 deg  (at the nodes)
                bounds_min + m <= p_k <= bounds_max - m, |p_k - warm start| <= trust (per axis)
                0.3 T0 <= T <= min(3 T0, arrive_by)
    (margins: the rate and pitch limits must also hold between the nodes).

The actuators are states of the NLP and their rates its controls, so the
optimiser's actuator profile keeps the slew limits of
:mod:`rksp.dynamics.actuators` at every instant, not only at the nodes (the
ramp is linear, so the node bounds on range hold in between too).  The
actuators' first-order lags (0.1 s, 0.5 s) are not resolvable at ~5 s
intervals; the certificate's tracker flies the profile through the full
actuator model (:func:`rksp.dynamics.tracking.track`).

The constraints ``g`` are a table of named rows (:class:`Constraint`), in the
order above; their bounds do not depend on the call and are assembled once
when the solver is built.  The bounds on the variables depend on the call
(bounds, warm start, trust).  The solver is built once per problem shape
(vehicle, N, half-space slots) and cached
(:mod:`rksp.planner.npo.solver_cache`); the start, goal, bounds and
half-spaces are parameters.  IPOPT stops at the request's deadline (an
iteration callback).  Build and solve times are reported separately.  IPOPT's
derivatives are the compiled interval blocks of
:mod:`rksp.planner.npo.nlp_derivatives` (``compiled_derivatives=False``: CasADi's
automatic derivatives of the same ``f`` and ``g``, the reference they are
tested and benchmarked against).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from rksp.dynamics.actuators import thrust_rate_max
from rksp.dynamics.current import STILL_WATER, CurrentField, relative_velocity
from rksp.dynamics.integrator import rk4
from rksp.dynamics.model import auv_ode, euler_rates
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.state import (
    ELEVATOR,
    NU,
    NX,
    PHI,
    POSITION,
    RUDDER,
    THETA,
    Expr,
    Q,
    R,
    U,
)
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.problem import Goal
from rksp.planner.npo.corridor import HalfSpaces
from rksp.planner.npo.derivatives import interval_pieces
from rksp.planner.npo.nlp_derivatives import Layout, hessian_function, jacobian_function
from rksp.planner.npo.objective_terms import (
    OCPTerms,
    energy_cost,
    speed_envelope,
    surge_through_water,
)
from rksp.planner.npo.stop_callback import DeadlineCallback

W_RATE = 1.0      # s per (fin_max)^2 of fin change over an interval
W_FIN = 0.05      # s per (fin_max)^2 of fin deflection
GOAL_MARGIN = 1.0  # m inside the goal ball
BOUND_MARGIN = 0.5  # m inside the bounds
JIT_OPTIONS: dict[str, Any] = {}
RATE_MARGIN = 0.95  # node rate constraints at this fraction of the limit (rates peak between nodes)
PITCH_MARGIN = 0.008726646259971648  # rad (0.5 deg): node pitch bound inside the limit, same reason
FINS = slice(RUDDER, ELEVATOR + 1)   # the fin actuators (and their rates)
NZ = NX + NU                         # NLP state: vehicle state and actuator positions


@dataclass(frozen=True)
class OCPShape:
    """What the cached solver depends on: vehicle, ``nodes`` N intervals, ``slots``
    half-spaces per node, ``substeps`` RK4 steps per interval, whether the cost is
    energy (else time), the current the vehicle flies in, and whether the speed band
    rows are there (objectives without a band leave them out: 2 (4N + 1) rows fewer)."""

    vehicle: VehicleParameters
    nodes: int
    slots: int
    substeps: int
    energy: bool = False
    current: CurrentField = STILL_WATER
    speed_band: bool = True
    compiled_derivatives: bool = True


@dataclass(frozen=True)
class WarmStart:
    """Initial guess: node states (N+1, 12), actuators at the nodes (N+1, 3: rad, rad, N),
    final time ``T`` (s); the rates are the actuators' changes over the intervals."""

    states: np.ndarray
    actuators: np.ndarray
    T: float

    @property
    def nodes(self) -> int:
        """Shooting intervals N."""
        return len(self.states) - 1


@dataclass(frozen=True)
class OCPSolution:
    """IPOPT's answer: node states (N+1, 12), actuators at the nodes (N+1, 3: rad, rad, N),
    their rates over each interval (N, 3: rad/s, rad/s, N/s), final time ``T`` (s) and
    the constraint values ``g``; ``converged`` (IPOPT's success), ``interrupted`` (stopped by
    the deadline), ``ipopt_return`` (IPOPT's return status, verbatim), iterations, and
    the solver's build and this solve's wall times (s)."""

    states: np.ndarray
    actuators: np.ndarray
    rates: np.ndarray
    T: float
    g: np.ndarray
    converged: bool
    interrupted: bool
    ipopt_return: str
    iterations: int
    build_s: float
    solve_s: float


@dataclass(frozen=True)
class Constraint:
    """One row of the constraint table: ``lower <= expression <= upper`` (elementwise;
    the bounds are scalars or arrays of the expression's size)."""

    name: str
    expression: Expr
    lower: float | np.ndarray
    upper: float | np.ndarray

    @property
    def size(self) -> int:
        """Number of scalar constraints in the row."""
        return int(self.expression.numel())


def _ramped_ode(p: VehicleParameters, current: CurrentField) -> ca.Function:
    """``d(x, a)/dt = (f(x, a), r)``: the model with its actuators ramped at rates ``r``."""
    z, r = ca.SX.sym("z", NZ), ca.SX.sym("r", NU)
    return ca.Function("ramped_model", [z, r],
                       [ca.vertcat(auv_ode(p, current)(z[:NX], z[NX:]), r)])


def _constraints(shape: OCPShape, Z: Expr, rates: Expr, T: Expr,
                 par: dict[str, Expr]) -> tuple[Constraint, ...]:
    """The constraint table of the module docstring, in its order (``Z``: vehicle states
    over actuators at the nodes, ``rates``: the actuators' rates)."""
    p, n, slots = shape.vehicle, shape.nodes, shape.slots
    h = T / n
    zs, rs, hs = ca.SX.sym("z", NZ), ca.SX.sym("r", NU), ca.SX.sym("h")
    ode, z, steps = _ramped_ode(p, shape.current), zs, []
    for _ in range(shape.substeps):
        z = rk4(ode, z, rs, hs / shape.substeps)
        steps.append(z)
    interval = ca.Function("interval", [zs, rs, hs], [steps[-1], ca.horzcat(*steps[:-1])])
    ends, inner = interval.map(n, "thread", 2)(Z[:, :-1], rates, ca.repmat(h, 1, n))
    gaps = Z[:, 1:] - ends
    # the rate limits hold at the nodes and at the RK4 sub-steps between them
    X = ca.horzcat(Z[:NX, :], inner[:NX, :])
    theta_rate, psi_rate = euler_rates(X[PHI, :], X[THETA, :], X[Q, :], X[R, :])
    speed_low, speed_high = speed_envelope(n, shape.substeps, T, par["terms"])
    u_water = surge_through_water(X, shape.current)
    normals, offsets, drifts = par["normals"], par["offsets"], par["drifts"]
    clear = ca.vertcat(*[ca.sum1(normals[3 * s:3 * s + 3, :] * Z[POSITION, :]) - offsets[s, :]
                         - drifts[s, :] * T for s in range(slots)])
    end_gap = Z[POSITION, -1] - par["goal"]
    pitch_rate, yaw_rate = RATE_MARGIN * p.pitch_rate_max, RATE_MARGIN * p.yaw_rate_max
    pitch = p.pitch_cmd_max - PITCH_MARGIN
    # at most half the radius: (r - GOAL_MARGIN)^2 would grow again for r < GOAL_MARGIN
    goal_margin = ca.fmin(GOAL_MARGIN, par["goal_r"] / 2)
    band = (
        Constraint("speed_above", ca.vec(u_water - speed_low), 0.0, np.inf),
        Constraint("speed_below", ca.vec(speed_high - u_water), 0.0, np.inf),
    ) if shape.speed_band else ()
    return (
        Constraint("initial_state", Z[:, 0] - ca.vertcat(par["x_start"], par["u_start"]),
                   0.0, 0.0),
        Constraint("dynamics_gaps", ca.vec(gaps), 0.0, 0.0),
        Constraint("pitch_rate", ca.vec(theta_rate), -pitch_rate, pitch_rate),
        Constraint("yaw_rate", ca.vec(psi_rate), -yaw_rate, yaw_rate),
        Constraint("pitch_between", ca.vec(inner[THETA, :]), -pitch, pitch),
        *band,
        Constraint("clearance", ca.vec(clear), 0.0, np.inf),
        Constraint("goal", ca.dot(end_gap, end_gap) - (par["goal_r"] - goal_margin) ** 2,
                   -np.inf, 0.0),
    )


def _objective(shape: OCPShape, Z: Expr, rates: Expr, T: Expr, terms: Expr) -> Expr:
    """Final time (or the energy over the reference power, s) plus the fin-change and
    fin-deflection penalties (s)."""
    scale = shape.vehicle.fin_max**2
    h = T / shape.nodes
    change = rates[FINS, :] * h
    penalties = (W_RATE * ca.sumsqr(change) / scale
                 + W_FIN * ca.sumsqr(Z[NX + RUDDER:NX + ELEVATOR + 1, :]) / scale)
    if not shape.energy:
        return T + penalties
    return energy_cost(Z, T, shape.nodes, shape.current, terms) + penalties


#: MUMPS's fill-reducing ordering: approximate minimum degree.  Its default (automatic,
#: which chose as METIS does here) took 18-23 % longer per solve on the built-in
#: scenarios' refinements (maze-like seeds 0-1: 4.07 and 7.08 s against 3.29 and
#: 5.81 s; narrow-passage 1.57/1.38 against 1.21/1.15 s; open-water 0.48/0.46 against
#: 0.42/0.42 s), with the same iterations and optima (2-core Xeon, 2026-12-14)
MUMPS_PIVOT_ORDER = 0


def _ipopt_options(callback: DeadlineCallback) -> dict[str, Any]:
    # NaN trial points (RK4 over a wild step) are rejected by IPOPT's line search;
    # the outcome is in the status, so their evaluation warnings are not printed
    return {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
            "show_eval_warnings": False,
            "ipopt.tol": 1e-6, "ipopt.acceptable_tol": 1e-4, "ipopt.max_iter": 500,
            "ipopt.mu_strategy": "adaptive", "ipopt.mumps_pivot_order": MUMPS_PIVOT_ORDER,
            "iteration_callback": callback, **JIT_OPTIONS}


def _decision_variables(n: int) -> tuple[Expr, Expr, Expr, Expr]:
    """``w`` = [vec Z, vec R, T] and its parts: node states over actuators Z (NZ x N+1),
    actuator rates R (NU x N), final time T."""
    w = ca.MX.sym("w", NZ * (n + 1) + NU * n + 1)
    Z = ca.reshape(w[:NZ * (n + 1)], NZ, n + 1)
    rates = ca.reshape(w[NZ * (n + 1):NZ * (n + 1) + NU * n], NU, n)
    return w, Z, rates, w[-1]


def _parameters(n: int, slots: int) -> tuple[Expr, dict[str, Expr]]:
    """The parameter vector and its named parts (each column-major in it)."""
    parts = (("x_start", NX, 1), ("u_start", NU, 1), ("goal", 3, 1), ("goal_r", 1, 1),
             ("normals", 3 * slots, n + 1), ("offsets", slots, n + 1),
             ("drifts", slots, n + 1), ("terms", 5, 1))
    params = ca.MX.sym("p", sum(rows * cols for _, rows, cols in parts))
    par, at = {}, 0
    for name, rows, cols in parts:
        par[name] = ca.reshape(params[at:at + rows * cols], rows, cols)
        at += rows * cols
    return params, par


class MultipleShootingOCP:
    """A built DMS solver for one :class:`OCPShape`; call :meth:`solve` per problem.

    ``constraints`` is the table of ``g`` rows; ``lbg`` and ``ubg`` its bounds.
    """

    def __init__(self, shape: OCPShape) -> None:
        started = time.perf_counter()
        self.shape = shape
        n, slots = shape.nodes, shape.slots
        w, Z, rates, T = _decision_variables(n)
        params, par = _parameters(n, slots)
        self.constraints = _constraints(shape, Z, rates, T, par)
        sizes = [row.size for row in self.constraints]
        ends = np.cumsum([0, *sizes])
        self._rows = {row.name: slice(int(a), int(b))
                      for row, a, b in zip(self.constraints, ends[:-1], ends[1:], strict=True)}
        self.lbg = np.concatenate([np.broadcast_to(row.lower, row.size)
                                   for row in self.constraints]).astype(float)
        self.ubg = np.concatenate([np.broadcast_to(row.upper, row.size)
                                   for row in self.constraints]).astype(float)
        self._layout = (NZ * (n + 1), NU * n)
        self._callback = DeadlineCallback(w.numel(), int(ends[-1]), params.numel())
        g = ca.vertcat(*(row.expression for row in self.constraints))
        nlp = {"x": w, "f": _objective(shape, Z, rates, T, par["terms"]), "g": g, "p": params}
        options = _ipopt_options(self._callback)
        self.derivatives = "casadi"
        if shape.compiled_derivatives:
            layout = Layout(n, shape.substeps, slots, self._rows, int(ends[-1]))
            pieces = interval_pieces(shape.vehicle, shape.current, shape.substeps, W_FIN, W_RATE)
            options["jac_g"] = jacobian_function(layout, pieces, w, params, g)
            options["hess_lag"] = hessian_function(layout, pieces, w, params, shape.energy)
            self.derivatives = pieces.backend
        self.solver = ca.nlpsol("npo", "ipopt", nlp, options)
        self.build_time = time.perf_counter() - started

    def _surge_at_start(self, x_start: np.ndarray) -> float:
        current = self.shape.current
        if current.is_still:
            return float(x_start[U])
        return float(relative_velocity(x_start[None, :], current)[0, 0])

    def rows(self, name: str) -> slice:
        """Where the row ``name`` sits in ``g`` (and in ``lbg``, ``ubg``)."""
        return self._rows[name]

    def _variable_bounds(self, bounds: tuple[np.ndarray, np.ndarray], T_guess: float,
                         corridor: np.ndarray, trust: float, arrive_by: float | None
                         ) -> tuple[np.ndarray, np.ndarray]:
        p, n = self.shape.vehicle, self.shape.nodes
        lo_x = np.full((NZ, n + 1), -np.inf)
        hi_x = np.full((NZ, n + 1), np.inf)
        # inside the bounds, and within ``trust`` m (per axis) of the warm start
        lo_x[POSITION] = np.maximum((bounds[0] + BOUND_MARGIN)[:, None], corridor.T - trust)
        hi_x[POSITION] = np.minimum((bounds[1] - BOUND_MARGIN)[:, None], corridor.T + trust)
        lo_x[THETA], hi_x[THETA] = -(p.pitch_cmd_max - PITCH_MARGIN), p.pitch_cmd_max - PITCH_MARGIN
        lo_x[NX:] = np.array([[-p.fin_max], [-p.fin_max], [p.thrust_min]])
        hi_x[NX:] = np.array([[p.fin_max], [p.fin_max], [p.thrust_max]])
        slew = np.array([[p.fin_rate_max], [p.fin_rate_max], [thrust_rate_max(p)]])
        lo_u, hi_u = np.tile(-slew, (1, n)), np.tile(slew, (1, n))
        T_max = 3.0 * T_guess if arrive_by is None else min(3.0 * T_guess, arrive_by)
        T_min = min(0.3 * T_guess, T_max)
        lbw = np.concatenate([lo_x.ravel(order="F"), lo_u.ravel(order="F"), [T_min]])
        ubw = np.concatenate([hi_x.ravel(order="F"), hi_u.ravel(order="F"), [T_max]])
        return lbw, ubw

    def solve(self, x_start: np.ndarray, u_start: np.ndarray, goal: Goal,
              bounds: tuple[np.ndarray, np.ndarray], half_spaces: HalfSpaces, warm: WarmStart,
              deadline: Deadline, trust: float, terms: OCPTerms | None = None) -> OCPSolution:
        """Solve from ``warm`` until converged, failed, or ``deadline`` passes.

        Parameters
        ----------
        x_start : start state (12); u_start : the actuators there (3: rad, rad, N).
        goal : the ball (m) the last node must end in, ``min(GOAL_MARGIN, r / 2)`` m inside.
        bounds : (bounds_min, bounds_max) of the positions (m), ``BOUND_MARGIN`` m inside.
        half_spaces : per node (N+1, slots); half-space ``s`` of node ``k`` is
            ``normals[k, s] . p_k - drifts[k, s] T >= offsets[k, s]``.
        warm : the warm start; node positions stay within ``trust`` m (per axis) of it.
        deadline : IPOPT is stopped (``interrupted``) once it has passed.
        terms : the objective's speed band, energy figures and arrival deadline
            (default: none of them).
        """
        terms = terms or OCPTerms()
        n, slots = self.shape.nodes, self.shape.slots
        params = np.concatenate([x_start, u_start, goal.position, [goal.radius],
                                 half_spaces.normals.reshape(n + 1, 3 * slots).T.ravel(order="F"),
                                 half_spaces.offsets.T.ravel(order="F"),
                                 half_spaces.drifts.T.ravel(order="F"),
                                 terms.parameters(self._surge_at_start(x_start))])
        guess = np.hstack([warm.states, warm.actuators])
        rates = np.diff(warm.actuators, axis=0) * (n / warm.T)
        w0 = np.concatenate([guess.ravel(), rates.ravel(), [warm.T]])
        lbw, ubw = self._variable_bounds(bounds, warm.T, warm.states[:, POSITION], trust,
                                         terms.arrive_by_s)
        w0 = np.clip(w0, lbw, ubw)
        self._callback.arm(deadline)
        started = time.perf_counter()
        out = self.solver(x0=w0, p=params, lbx=lbw, ubx=ubw, lbg=self.lbg, ubg=self.ubg)
        solve_time = time.perf_counter() - started
        stats = self.solver.stats()
        w = np.asarray(out["x"]).ravel()
        nz_total, nu_total = self._layout
        nodes = w[:nz_total].reshape(n + 1, NZ)
        return OCPSolution(
            states=nodes[:, :NX], actuators=nodes[:, NX:],
            rates=w[nz_total:nz_total + nu_total].reshape(n, NU), T=float(w[-1]),
            g=np.asarray(out["g"]).ravel(), converged=bool(stats["success"]),
            interrupted=self._callback.stopped, ipopt_return=str(stats["return_status"]),
            iterations=int(stats.get("iter_count", -1)), build_s=self.build_time,
            solve_s=solve_time)
