"""The NPO refinement: a direct-multiple-shooting OCP solved by IPOPT.

    minimise    T + w_rate * sum |du_fins|^2 / fin_max^2 + w_fin * sum |u_fins|^2 / fin_max^2
    over        X = [x_0 .. x_N] (12 x (N+1)), U = [u_0 .. u_{N-1}] (3 x N), T
    subject to  x_0 = x_start                                 (initial_state)
                x_{k+1} = RK4(f, x_k, u_k, T/N)               (dynamics_gaps; f = dynamics.model)
                |u_fin,k+1 - u_fin,k| <= fin_rate_max * T/N   (fin_rate; and from the start's
                                                              actuators)
                |theta_dot_k| <= 0.95 * 3 deg/s               (pitch_rate; eq. 5)
                |psi_dot_k| <= 0.95 * 3 deg/s                 (yaw_rate; eq. 5)
                n_ks . p_k - d_ks T >= b_ks                   (clearance: the half-spaces of
                                                              rksp.planner.npo.corridor;
                                                              d_ks != 0: a moving obstacle's)
                |p_N - goal|^2 <= (goal_radius - m)^2         (goal; m = min(1 m, r/2))
    and bounds  |rudder|, |elevator| <= fin_max,  thrust_min <= thrust <= thrust_max
                |theta_k| <= pitch_cmd_max - 0.5 deg
                bounds_min + m <= p_k <= bounds_max - m, |p_k - warm start| <= trust (per axis)
                0.3 T0 <= T <= 3 T0
    (margins: the rate and pitch limits must also hold between the nodes).

The constraints ``g`` are a table of named rows (:class:`Constraint`), in the
order above; their bounds do not depend on the call and are assembled once
when the solver is built.  The bounds on the variables depend on the call
(bounds, warm start, trust).  The solver is built once per problem shape
(vehicle, N, half-space slots) and cached; the start, goal, bounds and
half-spaces are parameters.  IPOPT stops at the request's deadline (an
iteration callback).  Build and solve times are reported separately.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from rksp.dynamics.integrator import rk4
from rksp.dynamics.model import auv_ode, euler_rates
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.state import ELEVATOR, NU, NX, PHI, POSITION, RUDDER, THETA, Expr, Q, R
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.problem import Goal
from rksp.planner.npo.corridor import HalfSpaces

W_RATE = 1.0      # s per (fin_max)^2 of fin change per interval
W_FIN = 0.05      # s per (fin_max)^2 of fin deflection
GOAL_MARGIN = 1.0  # m inside the goal ball
BOUND_MARGIN = 0.5  # m inside the bounds
JIT_OPTIONS: dict[str, Any] = {}
RATE_MARGIN = 0.95  # node rate constraints at this fraction of the limit (rates peak between nodes)
PITCH_MARGIN = 0.008726646259971648  # rad (0.5 deg): node pitch bound inside the limit, same reason
FINS = slice(RUDDER, ELEVATOR + 1)   # the fin controls


@dataclass(frozen=True)
class OCPShape:
    """What the cached solver depends on: vehicle, ``nodes`` N intervals, ``slots``
    half-spaces per node, ``substeps`` RK4 steps per interval."""

    vehicle: VehicleParameters
    nodes: int
    slots: int
    substeps: int


@dataclass(frozen=True)
class WarmStart:
    """Initial guess: node states (N+1, 12), controls (N, 3), final time ``T`` (s)."""

    states: np.ndarray
    controls: np.ndarray
    T: float


@dataclass(frozen=True)
class OCPSolution:
    """IPOPT's answer: node states (N+1, 12), controls (N, 3), final time ``T`` (s) and the
    constraint values ``g``; ``converged`` (IPOPT's success), ``interrupted`` (stopped by
    the deadline), ``ipopt_return`` (IPOPT's return status, verbatim), iterations, and
    the solver's build and this solve's wall times (s)."""

    states: np.ndarray
    controls: np.ndarray
    T: float
    g: np.ndarray
    converged: bool
    interrupted: bool
    ipopt_return: str
    iterations: int
    build_s: float
    solve_s: float


class DeadlineCallback(ca.Callback):
    """IPOPT iteration callback: requests a stop once the armed deadline has passed."""

    def __init__(self, nx: int, ng: int, np_: int) -> None:
        ca.Callback.__init__(self)
        self.nx, self.ng, self.np_ = nx, ng, np_
        self.deadline = Deadline.never()
        self.stopped = False
        self.construct("deadline", {})

    def arm(self, deadline: Deadline) -> None:
        """Watch ``deadline`` during the next solve."""
        self.deadline, self.stopped = deadline, False

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return str(ca.nlpsol_out(i))

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        name = ca.nlpsol_out(i)
        sizes = {"f": 1, "x": self.nx, "lam_x": self.nx, "g": self.ng, "lam_g": self.ng,
                 "p": self.np_, "lam_p": self.np_}
        return ca.Sparsity.dense(sizes.get(name, 0), 1)

    def eval(self, arg: list[Any]) -> list[int]:
        self.stopped = self.stopped or self.deadline.expired()
        return [1 if self.stopped else 0]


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


def _fin_changes(U: Expr, u_start: Expr) -> Expr:
    """Fin changes (2 x N, rad) per interval, the first from the start's actuators."""
    fins = ca.horzcat(u_start[FINS], U[FINS, :])
    return fins[:, 1:] - fins[:, :-1]


def _constraints(shape: OCPShape, X: Expr, U: Expr, T: Expr, dfins: Expr,
                 par: dict[str, Expr]) -> tuple[Constraint, ...]:
    """The constraint table of the module docstring, in its order (``dfins``: the
    symbolic fin changes, shared with the objective)."""
    p, n, slots = shape.vehicle, shape.nodes, shape.slots
    h = T / n
    xs, us, hs = ca.SX.sym("x", NX), ca.SX.sym("u", NU), ca.SX.sym("h")
    interval = ca.Function("interval", [xs, us, hs],
                           [rk4(auv_ode(p), xs, us, hs, shape.substeps)])
    gaps = X[:, 1:] - interval.map(n, "thread", 2)(X[:, :-1], U, ca.repmat(h, 1, n))
    theta_rate, psi_rate = euler_rates(X[PHI, :], X[THETA, :], X[Q, :], X[R, :])
    rate_cap = p.fin_rate_max * h
    normals, offsets, drifts = par["normals"], par["offsets"], par["drifts"]
    clear = ca.vertcat(*[ca.sum1(normals[3 * s:3 * s + 3, :] * X[POSITION, :]) - offsets[s, :]
                         - drifts[s, :] * T for s in range(slots)])
    end_gap = X[POSITION, -1] - par["goal"]
    pitch_rate, yaw_rate = RATE_MARGIN * p.pitch_rate_max, RATE_MARGIN * p.yaw_rate_max
    # at most half the radius: (r - GOAL_MARGIN)^2 would grow again for r < GOAL_MARGIN
    goal_margin = ca.fmin(GOAL_MARGIN, par["goal_r"] / 2)
    return (
        Constraint("initial_state", X[:, 0] - par["x_start"], 0.0, 0.0),
        Constraint("dynamics_gaps", ca.vec(gaps), 0.0, 0.0),
        Constraint("fin_rate", ca.vertcat(ca.vec(dfins - rate_cap), ca.vec(-dfins - rate_cap)),
                   -np.inf, 0.0),
        Constraint("pitch_rate", ca.vec(theta_rate), -pitch_rate, pitch_rate),
        Constraint("yaw_rate", ca.vec(psi_rate), -yaw_rate, yaw_rate),
        Constraint("clearance", ca.vec(clear), 0.0, np.inf),
        Constraint("goal", ca.dot(end_gap, end_gap) - (par["goal_r"] - goal_margin) ** 2,
                   -np.inf, 0.0),
    )


def _objective(p: VehicleParameters, U: Expr, T: Expr, dfins: Expr) -> Expr:
    """Final time plus the fin-change and fin-deflection penalties (s)."""
    scale = p.fin_max**2
    return T + W_RATE * ca.sumsqr(dfins) / scale + W_FIN * ca.sumsqr(U[FINS, :]) / scale


def _ipopt_options(callback: DeadlineCallback) -> dict[str, Any]:
    # NaN trial points (RK4 over a wild step) are rejected by IPOPT's line search;
    # the outcome is in the status, so their evaluation warnings are not printed
    return {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
            "show_eval_warnings": False,
            "ipopt.tol": 1e-6, "ipopt.acceptable_tol": 1e-4, "ipopt.max_iter": 500,
            "ipopt.mu_strategy": "adaptive", "iteration_callback": callback, **JIT_OPTIONS}


class MultipleShootingOCP:
    """A built DMS solver for one :class:`OCPShape`; call :meth:`solve` per problem.

    ``constraints`` is the table of ``g`` rows; ``lbg`` and ``ubg`` its bounds.
    """

    def __init__(self, shape: OCPShape) -> None:
        started = time.perf_counter()
        self.shape = shape
        n, slots = shape.nodes, shape.slots
        X, U, T = ca.MX.sym("X", NX, n + 1), ca.MX.sym("U", NU, n), ca.MX.sym("T")
        par = {"x_start": ca.MX.sym("x_start", NX), "u_start": ca.MX.sym("u_start", NU),
               "goal": ca.MX.sym("goal", 3), "goal_r": ca.MX.sym("goal_r"),
               "normals": ca.MX.sym("normals", 3 * slots, n + 1),
               "offsets": ca.MX.sym("offsets", slots, n + 1),
               "drifts": ca.MX.sym("drifts", slots, n + 1)}
        dfins = _fin_changes(U, par["u_start"])
        self.constraints = _constraints(shape, X, U, T, dfins, par)
        sizes = [row.size for row in self.constraints]
        ends = np.cumsum([0, *sizes])
        self._rows = {row.name: slice(int(a), int(b))
                      for row, a, b in zip(self.constraints, ends[:-1], ends[1:], strict=True)}
        self.lbg = np.concatenate([np.broadcast_to(row.lower, row.size)
                                   for row in self.constraints]).astype(float)
        self.ubg = np.concatenate([np.broadcast_to(row.upper, row.size)
                                   for row in self.constraints]).astype(float)
        w = ca.vertcat(ca.vec(X), ca.vec(U), T)
        params = ca.vertcat(par["x_start"], par["u_start"], par["goal"], par["goal_r"],
                            ca.vec(par["normals"]), ca.vec(par["offsets"]), ca.vec(par["drifts"]))
        self._layout = (NX * (n + 1), NU * n)
        self._callback = DeadlineCallback(w.numel(), int(ends[-1]), params.numel())
        nlp = {"x": w, "f": _objective(shape.vehicle, U, T, dfins),
               "g": ca.vertcat(*(row.expression for row in self.constraints)), "p": params}
        self.solver = ca.nlpsol("npo", "ipopt", nlp, _ipopt_options(self._callback))
        self.build_time = time.perf_counter() - started

    def rows(self, name: str) -> slice:
        """Where the row ``name`` sits in ``g`` (and in ``lbg``, ``ubg``)."""
        return self._rows[name]

    def _variable_bounds(self, bounds: tuple[np.ndarray, np.ndarray], T_guess: float,
                         corridor: np.ndarray, trust: float) -> tuple[np.ndarray, np.ndarray]:
        p, n = self.shape.vehicle, self.shape.nodes
        lo_x = np.full((NX, n + 1), -np.inf)
        hi_x = np.full((NX, n + 1), np.inf)
        # inside the bounds, and within ``trust`` m (per axis) of the warm start
        lo_x[POSITION] = np.maximum((bounds[0] + BOUND_MARGIN)[:, None], corridor.T - trust)
        hi_x[POSITION] = np.minimum((bounds[1] - BOUND_MARGIN)[:, None], corridor.T + trust)
        lo_x[THETA], hi_x[THETA] = -(p.pitch_cmd_max - PITCH_MARGIN), p.pitch_cmd_max - PITCH_MARGIN
        lo_u = np.tile([[-p.fin_max], [-p.fin_max], [p.thrust_min]], (1, n))
        hi_u = np.tile([[p.fin_max], [p.fin_max], [p.thrust_max]], (1, n))
        lbw = np.concatenate([lo_x.ravel(order="F"), lo_u.ravel(order="F"), [0.3 * T_guess]])
        ubw = np.concatenate([hi_x.ravel(order="F"), hi_u.ravel(order="F"), [3.0 * T_guess]])
        return lbw, ubw

    def solve(self, x_start: np.ndarray, u_start: np.ndarray, goal: Goal,
              bounds: tuple[np.ndarray, np.ndarray], half_spaces: HalfSpaces, warm: WarmStart,
              deadline: Deadline, trust: float) -> OCPSolution:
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
        """
        n, slots = self.shape.nodes, self.shape.slots
        params = np.concatenate([x_start, u_start, goal.position, [goal.radius],
                                 half_spaces.normals.reshape(n + 1, 3 * slots).T.ravel(order="F"),
                                 half_spaces.offsets.T.ravel(order="F"),
                                 half_spaces.drifts.T.ravel(order="F")])
        w0 = np.concatenate([warm.states.T.ravel(order="F"), warm.controls.T.ravel(order="F"),
                             [warm.T]])
        lbw, ubw = self._variable_bounds(bounds, warm.T, warm.states[:, POSITION], trust)
        w0 = np.clip(w0, lbw, ubw)
        self._callback.arm(deadline)
        started = time.perf_counter()
        out = self.solver(x0=w0, p=params, lbx=lbw, ubx=ubw, lbg=self.lbg, ubg=self.ubg)
        solve_time = time.perf_counter() - started
        stats = self.solver.stats()
        w = np.asarray(out["x"]).ravel()
        nx_total, nu_total = self._layout
        return OCPSolution(
            states=w[:nx_total].reshape(n + 1, NX),
            controls=w[nx_total:nx_total + nu_total].reshape(n, NU), T=float(w[-1]),
            g=np.asarray(out["g"]).ravel(), converged=bool(stats["success"]),
            interrupted=self._callback.stopped, ipopt_return=str(stats["return_status"]),
            iterations=int(stats.get("iter_count", -1)), build_s=self.build_time,
            solve_s=solve_time)


@lru_cache(maxsize=8)
def ocp_for(shape: OCPShape) -> MultipleShootingOCP:
    """The cached solver of a shape (built on first use)."""
    return MultipleShootingOCP(shape)
