"""The multiple-shooting OCP on small constructed cases: every kind of constraint, active.

Open water, 10 or 20 shooting intervals, real IPOPT.  Each case is built so
that one constraint binds at the optimum (the time-optimal path presses
against it), and the solution is checked to respect every row of the table.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from rksp.dynamics.actuators import thrust_rate_max
from rksp.dynamics.maneuvers import cruise_state
from rksp.dynamics.model import euler_rates
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.dynamics.state import NU, NX, PHI, PSI, THETA, Q, R, U
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.problem import Goal
from rksp.planner.npo.corridor import HalfSpaces
from rksp.planner.npo.ocp import (
    GOAL_MARGIN,
    PITCH_MARGIN,
    RATE_MARGIN,
    MultipleShootingOCP,
    OCPShape,
    OCPSolution,
    WarmStart,
)
from rksp.planner.npo.solver_cache import ocp_for

P = VehicleParameters.default()
TRIM = -P.Xuu * P.cruise_speed**2          # N, cruise thrust
START = cruise_state(30.0, P.cruise_speed)  # at the origin, heading x, 30 m deep
U_TRIM = np.array([0.0, 0.0, TRIM])
OPEN = (np.full(3, -500.0), np.full(3, 500.0))
ROWS = ("initial_state", "dynamics_gaps", "pitch_rate", "yaw_rate", "pitch_between",
        "speed_above", "speed_below", "clearance", "goal")
TOL = 1e-6


def straight(end: np.ndarray, n: int) -> WarmStart:
    """A straight run at cruise speed from ``START`` to ``end`` (m), heading at ``end``: not
    dynamically consistent (nor, after a turn, consistent with the start)."""
    delta = end - START[:3]
    X = np.tile(START, (n + 1, 1))
    X[:, :3] = START[:3] + np.linspace(0.0, 1.0, n + 1)[:, None] * delta
    X[:, PSI] = math.atan2(delta[1], delta[0])
    return WarmStart(X, np.tile(U_TRIM, (n + 1, 1)),
                     float(np.linalg.norm(delta)) / P.cruise_speed)


def flown(sim: ClosedLoopSimulator, depth: float, seconds: float, n: int) -> WarmStart:
    """The autopilot's depth change from ``START`` to ``depth`` (m) in ``seconds`` s, sampled
    at the ``n`` + 1 nodes."""
    roll = sim.rollout(sim.initial_state(START), np.array([0.0, depth, P.cruise_speed]),
                       round(seconds / sim.dt))
    index = np.linspace(0, len(roll.controls), n + 1).round().astype(int)
    actuators = roll.controls[np.minimum(index, len(roll.controls) - 1)]
    return WarmStart(roll.states[index], actuators, seconds)


def solve(warm: WarmStart, goal: Goal, half_spaces: HalfSpaces | None = None,
          u_start: np.ndarray = U_TRIM) -> tuple[MultipleShootingOCP, OCPSolution]:
    n = warm.nodes
    ocp = ocp_for(OCPShape(P, n, 1, 4))
    half_spaces = half_spaces or HalfSpaces.open_water(n, 1)
    solution = ocp.solve(START, u_start, goal, OPEN, half_spaces, warm, Deadline.never(), 60.0)
    assert solution.converged and not solution.interrupted, solution.ipopt_return
    assert solution.ipopt_return == "Solve_Succeeded"
    assert np.all(solution.g >= ocp.lbg - TOL) and np.all(solution.g <= ocp.ubg + TOL)
    assert np.abs(solution.g[ocp.rows("dynamics_gaps")]).max() < TOL
    assert np.abs(solution.g[ocp.rows("initial_state")]).max() < TOL
    return ocp, solution


def rates(states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return euler_rates(states[:, PHI], states[:, THETA], states[:, Q], states[:, R])


def test_the_table_names_every_row_and_its_bounds_have_the_g_size() -> None:
    n, slots = 10, 3
    ocp = ocp_for(OCPShape(P, n, slots, 4))
    assert tuple(row.name for row in ocp.constraints) == ROWS
    size = ocp.solver.size1_out("g")
    assert sum(row.size for row in ocp.constraints) == size == len(ocp.lbg) == len(ocp.ubg)
    expected = {"initial_state": NX + NU, "dynamics_gaps": (NX + NU) * n,
                "pitch_rate": 4 * n + 1, "yaw_rate": 4 * n + 1, "pitch_between": 3 * n,
                "speed_above": 4 * n + 1, "speed_below": 4 * n + 1,
                "clearance": slots * (n + 1), "goal": 1}
    covered = np.zeros(size, dtype=int)
    for name in ROWS:
        rows = ocp.rows(name)
        assert rows.stop - rows.start == expected[name]
        covered[rows] += 1
    assert np.all(covered == 1)
    assert np.all(ocp.lbg[ocp.rows("dynamics_gaps")] == 0.0)
    assert np.all(ocp.ubg[ocp.rows("dynamics_gaps")] == 0.0)
    assert np.all(ocp.ubg[ocp.rows("yaw_rate")] == pytest.approx(RATE_MARGIN * P.yaw_rate_max))
    assert np.isneginf(ocp.lbg[ocp.rows("goal")]).all() and np.isposinf(
        ocp.ubg[ocp.rows("clearance")]).all()


def test_the_time_optimum_ends_on_the_goal_ball_and_presses_on_a_half_space() -> None:
    goal = Goal(np.array([100.0, 3.0, 30.0]), 6.0)
    _, free = solve(straight(np.array([100.0, 0.0, 30.0]), 10), goal)
    wall = HalfSpaces.open_water(10, 1)
    wall.normals[:, 0], wall.offsets[:, 0] = [0.0, -1.0, 0.0], 0.0   # y <= 0
    ocp, pressed = solve(straight(np.array([100.0, 0.0, 30.0]), 10), goal, wall)
    for solution in (free, pressed):   # the goal row is active: the end is on the ball
        end = np.linalg.norm(solution.states[-1, :3] - goal.position)
        assert end == pytest.approx(goal.radius - GOAL_MARGIN, abs=1e-5)
    assert free.states[-1, 1] > 0.5          # unconstrained, it cuts towards the ball centre
    clearance = pressed.g[ocp.rows("clearance")]
    assert clearance.min() == pytest.approx(0.0, abs=1e-5)
    assert np.all(pressed.states[:, 1] <= 1e-6)
    assert pressed.T > free.T


def test_a_depth_change_reaches_the_pitch_bound_and_the_pitch_rate_limit(
        sim: ClosedLoopSimulator) -> None:
    warm = flown(sim, 45.0, 40.0, 10)
    end = warm.states[-1, :3] * np.array([0.9, 1.0, 1.0])   # steeper than the autopilot flew
    ocp, solution = solve(warm, Goal(end, 3.0))
    bound = P.pitch_cmd_max - PITCH_MARGIN
    assert np.abs(solution.states[:, THETA]).max() == pytest.approx(bound, rel=1e-6)
    pitch_rate = solution.g[ocp.rows("pitch_rate")]
    assert np.abs(pitch_rate).max() == pytest.approx(RATE_MARGIN * P.pitch_rate_max, rel=1e-5)
    assert np.allclose(pitch_rate[:11], rates(solution.states)[0])


def test_a_turn_flies_at_the_yaw_rate_limit() -> None:
    ocp, solution = solve(straight(np.array([40.0, 60.0, 30.0]), 10),
                          Goal(np.array([40.0, 60.0, 30.0]), 4.0))
    yaw_rate = solution.g[ocp.rows("yaw_rate")]
    assert np.abs(yaw_rate).max() == pytest.approx(RATE_MARGIN * P.yaw_rate_max, rel=1e-5)
    assert np.allclose(yaw_rate[:11], rates(solution.states)[1])
    assert solution.states[-1, PSI] > math.radians(45.0)


def test_fins_far_from_their_need_move_at_the_slew_limit() -> None:
    # the start's elevator is at 9 deg; held, it would pitch too fast (from full
    # deflection no flight keeps the pitch-rate limit: the servo needs 0.75 s to centre)
    warm = straight(np.array([20.0, 0.0, 30.0]), 20)
    u_start = np.array([0.0, 0.6 * P.fin_max, TRIM])
    _, solution = solve(warm, Goal(np.array([20.0, 0.0, 30.0]), 3.0), u_start=u_start)
    assert np.allclose(solution.actuators[0], u_start, atol=TOL)
    # the elevator leaves full deflection at the servo's slew rate, and the ramp between
    # the nodes is the integrated rate: the profile keeps the slew limit at every instant
    assert np.abs(solution.rates[:, 1]).max() == pytest.approx(P.fin_rate_max, rel=1e-5)
    h = solution.T / 20
    assert np.allclose(np.diff(solution.actuators, axis=0), solution.rates * h, atol=1e-6)
    assert np.abs(solution.rates[:, 2]).max() <= thrust_rate_max(P) + TOL
    assert np.abs(solution.actuators[:, :2]).max() <= P.fin_max + TOL
    assert solution.actuators[:, 2].min() >= P.thrust_min - TOL


def test_a_thrust_change_is_a_ramp_within_the_thrust_slew() -> None:
    # from zero thrust, a short time-optimal run (intervals of ~0.3 s, shorter than the
    # 0.5 s the propeller needs for its whole range) wants full thrust at once
    warm = straight(np.array([12.0, 0.0, 30.0]), 20)
    u_start = np.array([0.0, 0.0, P.thrust_min])
    _, solution = solve(warm, Goal(np.array([12.0, 0.0, 30.0]), 1.0), u_start=u_start)
    assert solution.T / 20 < 0.5
    assert solution.rates[0, 2] == pytest.approx(thrust_rate_max(P), rel=1e-5)
    assert solution.actuators[1, 2] < P.thrust_max
    assert solution.actuators[:, 2].max() == pytest.approx(P.thrust_max, rel=1e-5)


def test_a_passed_deadline_interrupts_ipopt() -> None:
    warm = straight(np.array([100.0, 0.0, 30.0]), 10)
    ocp = ocp_for(OCPShape(P, 10, 1, 4))
    started = time.perf_counter()
    solution = ocp.solve(START, U_TRIM, Goal(np.array([100.0, 0.0, 30.0]), 6.0), OPEN,
                         HalfSpaces.open_water(10, 1), warm, Deadline(time.perf_counter()), 60.0)
    assert solution.interrupted and not solution.converged
    assert solution.ipopt_return == "User_Requested_Stop"
    assert solution.iterations <= 1
    assert time.perf_counter() - started < 1.0
    assert solution.states.shape == (11, NX) and solution.states[0, U] == pytest.approx(
        P.cruise_speed)


def test_objectives_without_a_speed_band_leave_its_rows_out() -> None:
    ocp = ocp_for(OCPShape(P, 10, 3, 4, speed_band=False))
    names = tuple(row.name for row in ocp.constraints)
    assert names == tuple(n for n in ROWS if not n.startswith("speed_"))
