"""The NPO refinement: a direct-multiple-shooting OCP solved by IPOPT.

    minimise    T + w_rate * sum |du_fins|^2 / fin_max^2 + w_fin * sum |u_fins|^2 / fin_max^2
    over        X = [x_0 .. x_N] (12 x (N+1)), U = [u_0 .. u_{N-1}] (3 x N), T
    subject to  x_0 = x_start
                x_{k+1} = RK4(f, x_k, u_k, T/N)          (gap closing; f = dynamics.model)
                |rudder|, |elevator| <= fin_max,  thrust_min <= thrust <= thrust_max
                |u_fin,k+1 - u_fin,k| <= fin_rate_max * T/N  (and from the start's actuators)
                |theta_k| <= pitch_cmd_max - 0.5 deg,  |theta_dot_k|, |psi_dot_k| <= 0.95 * 3 deg/s
                (margins: the limits must also hold between the nodes)
                bounds_min + m <= p_k <= bounds_max - m
                n_ks . p_k - d_ks T >= b_ks               (rksp.planner.npo.corridor half-spaces;
                                                           d_ks != 0: a moving obstacle's)
                |p_N - goal|^2 <= (goal_radius - m)^2

The solver is built once per problem shape (vehicle, N, half-space slots)
and cached; the start, goal, bounds and half-spaces are parameters.  Build
and solve times are reported separately.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np
from rksp.dynamics.integrator import rk4
from rksp.dynamics.model import auv_ode
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.state import NU, NX

W_RATE = 1.0      # s per (fin_max)^2 of fin change per interval
W_FIN = 0.05      # s per (fin_max)^2 of fin deflection
GOAL_MARGIN = 1.0  # m inside the goal ball
BOUND_MARGIN = 0.5  # m inside the bounds
JIT_OPTIONS: dict = {}
RATE_MARGIN = 0.95  # node rate constraints at this fraction of the limit (rates peak between nodes)
PITCH_MARGIN = 0.008726646259971648  # rad (0.5 deg): node pitch bound inside the limit, same reason


@dataclass(frozen=True)
class OCPShape:
    """What the cached solver depends on."""

    vehicle: VehicleParameters
    nodes: int          # N intervals
    slots: int          # half-spaces per node
    substeps: int       # RK4 steps per interval


@dataclass(frozen=True)
class OCPSolution:
    """IPOPT's answer: states (N+1, 12), controls (N, 3), final time T (s)."""

    states: np.ndarray
    controls: np.ndarray
    T: float
    status: str
    success: bool
    iterations: int
    build_time: float
    solve_time: float


class _Deadline(ca.Callback):
    """IPOPT iteration callback that requests a stop once a wall-clock deadline passes."""

    def __init__(self, nx: int, ng: int, np_: int) -> None:
        ca.Callback.__init__(self)
        self.nx, self.ng, self.np_ = nx, ng, np_
        self.deadline = float("inf")
        self.construct("deadline", {})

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

    def eval(self, arg: list) -> list:
        return [1 if time.perf_counter() > self.deadline else 0]


class MultipleShootingOCP:
    """A built DMS solver for one :class:`OCPShape`; call :meth:`solve` per problem."""

    def __init__(self, shape: OCPShape) -> None:
        started = time.perf_counter()
        self.shape = shape
        p, n, slots = shape.vehicle, shape.nodes, shape.slots
        X = ca.MX.sym("X", NX, n + 1)
        U = ca.MX.sym("U", NU, n)
        T = ca.MX.sym("T")
        x_start, u_start = ca.MX.sym("x_start", NX), ca.MX.sym("u_start", NU)
        goal, goal_r = ca.MX.sym("goal", 3), ca.MX.sym("goal_r")
        normals = ca.MX.sym("normals", 3 * slots, n + 1)
        offsets = ca.MX.sym("offsets", slots, n + 1)
        drifts = ca.MX.sym("drifts", slots, n + 1)
        h = T / n
        xs, us, hs = ca.SX.sym("x", NX), ca.SX.sym("u", NU), ca.SX.sym("h")
        interval = ca.Function("interval", [xs, us, hs],
                               [rk4(auv_ode(p), xs, us, hs, shape.substeps)])
        gaps = X[:, 1:] - interval.map(n, "thread", 2)(X[:, :-1], U, ca.repmat(h, 1, n))
        phi, theta, q, r = X[3, :], X[4, :], X[10, :], X[11, :]
        theta_rate = ca.cos(phi) * q - ca.sin(phi) * r
        psi_rate = (ca.sin(phi) * q + ca.cos(phi) * r) / ca.cos(theta)
        fins = ca.horzcat(u_start[:2], U[:2, :])
        dfins = fins[:, 1:] - fins[:, :-1]
        rate_cap = p.fin_rate_max * h
        clear = ca.vertcat(*[ca.sum1(normals[3 * s:3 * s + 3, :] * X[0:3, :]) - offsets[s, :]
                             - drifts[s, :] * T for s in range(slots)])
        end_gap = X[0:3, -1] - goal
        g = [X[:, 0] - x_start, ca.vec(gaps), ca.vec(dfins - rate_cap), ca.vec(-dfins - rate_cap),
             ca.vec(theta_rate), ca.vec(psi_rate), ca.vec(clear),
             ca.dot(end_gap, end_gap) - (goal_r - GOAL_MARGIN) ** 2]
        scale = p.fin_max**2
        objective = T + W_RATE * ca.sumsqr(dfins) / scale + W_FIN * ca.sumsqr(U[:2, :]) / scale
        w = ca.vertcat(ca.vec(X), ca.vec(U), T)
        params = ca.vertcat(x_start, u_start, goal, goal_r, ca.vec(normals), ca.vec(offsets),
                            ca.vec(drifts))
        self._layout = (NX * (n + 1), NU * n)
        self._g_sizes = [int(e.numel()) for e in g]
        self._deadline = _Deadline(w.numel(), sum(self._g_sizes), params.numel())
        # NaN trial points (RK4 over a wild step) are rejected by IPOPT's line search;
        # the outcome is in the status, so their evaluation warnings are not printed
        options = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                   "show_eval_warnings": False,
                   "ipopt.tol": 1e-6, "ipopt.acceptable_tol": 1e-4, "ipopt.max_iter": 500,
                   "ipopt.mu_strategy": "adaptive", "iteration_callback": self._deadline,
                   **JIT_OPTIONS}
        self.solver = ca.nlpsol("npo", "ipopt", {"x": w, "f": objective, "g": ca.vertcat(*g),
                                                 "p": params}, options)
        self.build_time = time.perf_counter() - started

    def _bounds(self, bounds_min: np.ndarray, bounds_max: np.ndarray, T_guess: float,
                corridor: np.ndarray, trust: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        p, n = self.shape.vehicle, self.shape.nodes
        lo_x = np.full((NX, n + 1), -np.inf)
        hi_x = np.full((NX, n + 1), np.inf)
        # inside the bounds, and within ``trust`` m (per axis) of the warm start
        lo_x[0:3] = np.maximum((bounds_min + BOUND_MARGIN)[:, None], corridor.T - trust)
        hi_x[0:3] = np.minimum((bounds_max - BOUND_MARGIN)[:, None], corridor.T + trust)
        lo_x[4], hi_x[4] = -(p.pitch_cmd_max - PITCH_MARGIN), p.pitch_cmd_max - PITCH_MARGIN
        lo_u = np.tile([[-p.fin_max], [-p.fin_max], [p.thrust_min]], (1, n))
        hi_u = np.tile([[p.fin_max], [p.fin_max], [p.thrust_max]], (1, n))
        lbw = np.concatenate([lo_x.ravel(order="F"), lo_u.ravel(order="F"), [0.3 * T_guess]])
        ubw = np.concatenate([hi_x.ravel(order="F"), hi_u.ravel(order="F"), [3.0 * T_guess]])
        rate, pitch_rate = RATE_MARGIN * p.yaw_rate_max, RATE_MARGIN * p.pitch_rate_max
        eq, ineq = 0.0, -np.inf
        lbg = np.concatenate([np.full(self._g_sizes[0] + self._g_sizes[1], eq),
                              np.full(self._g_sizes[2] + self._g_sizes[3], ineq),
                              np.full(self._g_sizes[4], -pitch_rate),
                              np.full(self._g_sizes[5], -rate),
                              np.zeros(self._g_sizes[6]), [ineq]])
        ubg = np.concatenate([np.full(self._g_sizes[0] + self._g_sizes[1], eq),
                              np.zeros(self._g_sizes[2] + self._g_sizes[3]),
                              np.full(self._g_sizes[4], pitch_rate),
                              np.full(self._g_sizes[5], rate),
                              np.full(self._g_sizes[6], np.inf), [0.0]])
        return lbw, ubw, lbg, ubg

    def solve(self, x_start: np.ndarray, u_start: np.ndarray, goal: np.ndarray,
              goal_radius: float, bounds_min: np.ndarray, bounds_max: np.ndarray,
              normals: np.ndarray, offsets: np.ndarray, drifts: np.ndarray, X0: np.ndarray,
              U0: np.ndarray, T0: float, wall_time: float, trust: float) -> OCPSolution:
        """Solve from the warm start ``(X0 (N+1, 12), U0 (N, 3), T0)`` within ``wall_time`` s;
        node positions stay within ``trust`` m (per axis) of the warm start.  Half-space
        ``s`` of node ``k``: ``normals[k, s] . p_k - drifts[k, s] T >= offsets[k, s]``."""
        n, slots = self.shape.nodes, self.shape.slots
        params = np.concatenate([x_start, u_start, goal, [goal_radius],
                                 normals.reshape(n + 1, 3 * slots).T.ravel(order="F"),
                                 offsets.T.ravel(order="F"), drifts.T.ravel(order="F")])
        w0 = np.concatenate([X0.T.ravel(order="F"), U0.T.ravel(order="F"), [T0]])
        lbw, ubw, lbg, ubg = self._bounds(bounds_min, bounds_max, T0, X0[:, :3], trust)
        w0 = np.clip(w0, lbw, ubw)
        started = time.perf_counter()
        self._deadline.deadline = started + wall_time
        out = self.solver(x0=w0, p=params, lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg)
        solve_time = time.perf_counter() - started
        stats = self.solver.stats()
        self.last_stats = stats
        w = np.asarray(out["x"]).ravel()
        nx_total, nu_total = self._layout
        states = w[:nx_total].reshape(n + 1, NX)
        controls = w[nx_total:nx_total + nu_total].reshape(n, NU)
        return OCPSolution(states, controls, float(w[-1]), str(stats["return_status"]),
                           bool(stats["success"]), int(stats.get("iter_count", -1)),
                           self.build_time, solve_time)


@lru_cache(maxsize=8)
def ocp_for(shape: OCPShape) -> MultipleShootingOCP:
    """The cached solver of a shape (built on first use)."""
    return MultipleShootingOCP(shape)
