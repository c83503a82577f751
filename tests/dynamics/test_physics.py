"""Physics of the model and the autopilot: assertions on behaviour, not code paths.

The documented figures (README, "Measured figures") are repeated here; a
change to the model that moves them must update both.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rksp.dynamics import maneuvers as mv
from rksp.dynamics.model import mass_matrix
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.dynamics.state import PHI, THETA, U

DOC_SURGE_AT_NOMINAL_THRUST = 1.088     # m/s, sqrt(X_prop / -Xuu) with X_prop = 5.12 N
DOC_AUTOPILOT_TURN_RADIUS = 31.0        # m, at 2.85 deg/s (the 3 deg/s limit less the
#                                          autopilot's 0.15 deg/s margin) and 1.543 m/s
DOC_FULL_RUDDER_TURN_RADIUS = 2.55      # m, open loop, rudder +15 deg, cruise thrust
RATE_LIMIT = math.radians(3.0)
TOL = 1.05


def test_nominal_thrust_gives_documented_steady_surge_speed(sim: ClosedLoopSimulator) -> None:
    p = sim.params
    assert math.sqrt(p.X_prop / -p.Xuu) == pytest.approx(DOC_SURGE_AT_NOMINAL_THRUST, rel=1e-3)
    # zero fins, from rest: the surge transient (time constant ~3.4 s) is over after 30 s,
    # before the slow open-loop pitch mode has grown
    speed = mv.steady_surge_speed(sim, p.X_prop, duration=30.0)
    assert speed == pytest.approx(DOC_SURGE_AT_NOMINAL_THRUST, rel=0.02)


def test_autopilot_holds_table1_cruise_speed(sim: ClosedLoopSimulator) -> None:
    p = sim.params
    s = sim.initial_state(mv.cruise_state(30.0, 0.5))
    roll = sim.rollout(s, np.array([0.0, 30.0, p.cruise_speed]), 3000)
    tail = roll.states[-1000:, U]
    assert tail.mean() == pytest.approx(1.5433, rel=0.02)
    assert tail.std() < 1e-3


@pytest.mark.parametrize("straight", [True, False])
def test_zero_fins_600s_no_divergence(sim: ClosedLoopSimulator, straight: bool) -> None:
    p = sim.params
    x0 = mv.cruise_state(30.0, DOC_SURGE_AT_NOMINAL_THRUST)
    if not straight:
        x0[7], x0[10], x0[11] = 0.05, 0.01, 0.01
    states = sim.open_loop(x0, np.tile([0.0, 0.0, p.X_prop], (6000, 1)))
    assert np.all(np.isfinite(states))
    assert np.abs(states[:, THETA]).max() < math.radians(30.0)
    assert np.abs(states[:, PHI]).max() < math.radians(20.0)
    assert np.abs(states[:, 6:9]).max() < 1.5
    assert np.abs(states[:, 9:12]).max() < 0.5
    # bounded: the last 100 s stay in the envelope of the 100 s before them
    late, earlier = states[-1000:, 6:], states[-2000:-1000, 6:]
    assert np.all(np.abs(late).max(axis=0) <= 1.1 * np.abs(earlier).max(axis=0) + 1e-6)


def _kinetic_energy(states: np.ndarray, p: VehicleParameters) -> np.ndarray:
    nu = states[:, 6:12]
    return 0.5 * np.einsum("ni,ij,nj->n", nu, mass_matrix(p), nu)


def test_kinetic_energy_decays_with_zero_thrust(sim: ClosedLoopSimulator) -> None:
    p = sim.params
    x0 = mv.cruise_state(30.0, p.cruise_speed)
    x0[7], x0[8], x0[9], x0[10], x0[11] = 0.1, -0.05, 0.05, 0.02, -0.03
    states = sim.open_loop(x0, np.zeros((6000, 3)))
    kinetic = _kinetic_energy(states, p)
    assert kinetic[-1] < 0.01 * kinetic[0]
    assert kinetic.max() <= kinetic[0] * 1.0001
    # kinetic plus the potential energy of the roll/pitch restoring moment (B = W) is
    # dissipated by the hydrodynamic damping: it never grows from one 10 s to the next
    potential = p.zg * p.W * (1.0 - np.cos(states[:, PHI]) * np.cos(states[:, THETA]))
    total = (kinetic + potential)[::100]
    assert np.all(np.diff(total) <= 1e-6 * total[0])


def test_turning_circle_under_autopilot(sim: ClosedLoopSimulator) -> None:
    turn = mv.autopilot_turn(sim)
    assert turn.radius == pytest.approx(DOC_AUTOPILOT_TURN_RADIUS, rel=0.05)
    reference = RATE_LIMIT - sim.gains.rate_margin
    assert turn.radius == pytest.approx(sim.params.cruise_speed / reference, rel=0.02)
    assert abs(turn.yaw_rate) == pytest.approx(reference, rel=0.02)
    assert abs(turn.yaw_rate) <= RATE_LIMIT


def test_turning_circle_at_full_rudder(sim: ClosedLoopSimulator) -> None:
    turn = mv.full_rudder_turn(sim)
    assert turn.radius == pytest.approx(DOC_FULL_RUDDER_TURN_RADIUS, rel=0.05)
    assert turn.yaw_rate < 0.0  # positive rudder turns to port (Nuudr < 0)


def _assert_limits(resp: mv.StepResponse, sim: ClosedLoopSimulator) -> None:
    p = sim.params
    assert resp.max_yaw_rate <= TOL * p.yaw_rate_max
    assert resp.max_pitch_rate <= TOL * p.pitch_rate_max
    assert resp.max_pitch <= p.pitch_cmd_max
    assert resp.max_fin <= p.fin_max + 1e-12
    assert resp.overshoot < 0.10
    assert math.isfinite(resp.settling_time)


def test_heading_step_of_90_deg(sim: ClosedLoopSimulator) -> None:
    resp = mv.heading_step(sim, math.pi / 2)
    _assert_limits(resp, sim)
    assert resp.settling_time < 60.0


@pytest.mark.parametrize("step", [20.0, -20.0])
def test_depth_step_of_20_m(sim: ClosedLoopSimulator, step: float) -> None:
    resp = mv.depth_step(sim, step)
    _assert_limits(resp, sim)
    assert resp.settling_time < 120.0
    limit = sim.params.pitch_cmd_max - sim.gains.pitch_margin
    assert resp.max_pitch == pytest.approx(limit, abs=math.radians(0.1))


def test_rk4_step_is_converged() -> None:
    coarse = ClosedLoopSimulator(dt=0.1, substeps=1)
    fine = ClosedLoopSimulator(dt=0.1, substeps=10)
    s0 = coarse.initial_state(mv.cruise_state(30.0, 1.5))
    ref = np.array([1.2, 45.0, 1.54])
    a = coarse.rollout(s0, ref, 900).states
    b = fine.rollout(s0, ref, 900).states
    assert np.abs(a[:, :3] - b[:, :3]).max() < 0.05
