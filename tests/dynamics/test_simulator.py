"""Simulator mechanics: actuators, rollouts, batches, guidance limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rksp.dynamics import maneuvers as mv
from rksp.dynamics import reference_numpy as ref
from rksp.dynamics.autopilot import limit_heading_command
from rksp.dynamics.simulator import NS, ClosedLoopSimulator


def test_open_loop_matches_numpy_rk4(sim: ClosedLoopSimulator) -> None:
    x0 = mv.cruise_state(20.0, 1.4)
    controls = np.tile([0.1, -0.05, 9.0], (200, 1))
    states = sim.open_loop(x0, controls)
    x = x0.copy()
    for k in range(200):
        x = ref.rk4_step(x, controls[k], sim.dt, sim.params)
    assert np.allclose(states[-1], x, rtol=1e-9, atol=1e-9)


def test_fins_respect_saturation_and_slew(sim: ClosedLoopSimulator) -> None:
    p = sim.params
    s0 = sim.initial_state(mv.cruise_state(30.0, 1.54))
    roll = sim.rollout(s0, np.array([math.pi, 80.0, 1.54]), 600)
    fins = roll.controls[:, :2]
    assert np.abs(fins).max() <= p.fin_max + 1e-12
    slew = np.abs(np.diff(np.vstack([[0.0, 0.0], fins]), axis=0)) / sim.dt
    assert slew.max() <= p.fin_rate_max * (1 + 1e-9)
    assert roll.controls[:, 2].min() >= p.thrust_min
    assert roll.controls[:, 2].max() <= p.thrust_max


def test_integrators_do_not_wind_up(sim: ClosedLoopSimulator) -> None:
    # an unreachable depth keeps the pitch loop saturated for minutes
    s0 = sim.initial_state(mv.cruise_state(30.0, 1.54))
    roll = sim.rollout(s0, np.array([0.0, 500.0, 1.54]), 3000)
    integrators = roll.final[15:]
    assert np.all(np.abs(integrators) < 10.0)
    # and the vehicle recovers promptly when the command becomes reachable
    back = sim.rollout(roll.final, np.array([0.0, roll.states[-1, 2] - 10.0, 1.54]), 1200)
    assert abs(back.states[-1, 2] - (roll.states[-1, 2] - 10.0)) < 0.5


def test_batch_rollout_equals_single_rollouts(sim: ClosedLoopSimulator) -> None:
    starts = np.stack([sim.initial_state(mv.cruise_state(10.0 + i, 1.54, 0.3 * i))
                       for i in range(4)])
    refs = np.array([[0.5 * i, 20.0, 1.54] for i in range(4)])
    states, controls = sim.rollout_batch(starts, refs, 150)
    assert states.shape == (4, 151, 12) and controls.shape == (4, 150, 3)
    for i in range(4):
        single = sim.rollout(starts[i], refs[i], 150)
        assert np.allclose(states[i], single.states, atol=1e-12)
        assert np.allclose(controls[i], single.controls, atol=1e-12)


def test_rollout_can_continue_from_its_final_state(sim: ClosedLoopSimulator) -> None:
    s0 = sim.initial_state(mv.cruise_state(30.0, 1.54))
    ref_ = np.array([0.7, 35.0, 1.54])
    whole = sim.rollout(s0, ref_, 200)
    first = sim.rollout(s0, ref_, 100)
    second = sim.rollout(first.final, ref_, 100)
    assert first.final.shape == (NS,)
    assert np.allclose(whole.states[-1], second.states[-1], atol=1e-12)


def test_rollout_rejects_a_misshapen_reference(sim: ClosedLoopSimulator) -> None:
    s0 = sim.initial_state(mv.cruise_state(30.0, 1.54))
    with pytest.raises(ValueError, match="reference"):
        sim.rollout(s0, np.zeros((5, 3)), 10)


@pytest.mark.parametrize(("psi", "desired", "expected"), [
    (0.0, 1.0, math.radians(30)), (0.0, -1.0, -math.radians(30)),
    (0.1, 0.2, 0.2), (3.0, -3.0, 3.0 + (2 * math.pi - 6.0)),
])
def test_heading_command_limited_to_30_deg(psi: float, desired: float, expected: float,
                                          sim: ClosedLoopSimulator) -> None:
    assert limit_heading_command(psi, desired, sim.params) == pytest.approx(expected)


def test_compiled_step_agrees_with_the_casadi_vm(sim: ClosedLoopSimulator) -> None:
    assert sim.backend == "compiled-c"  # gcc is part of the machine set-up
    vm = ClosedLoopSimulator(compiled=False)
    s0 = sim.initial_state(mv.cruise_state(30.0, 1.5))
    ref_ = np.array([2.0, 60.0, 1.54])
    a = sim.rollout(s0, ref_, 500).closed_loop
    b = vm.rollout(s0, ref_, 500).closed_loop
    assert vm.backend == "casadi-vm"
    assert np.allclose(a, b, rtol=1e-10, atol=1e-10)


def test_threaded_vm_batch_equals_single_rollouts() -> None:
    vm = ClosedLoopSimulator(compiled=False)
    starts = np.stack([vm.initial_state(mv.cruise_state(15.0, 1.54, 0.2 * i)) for i in range(3)])
    refs = np.array([[0.4 * i, 25.0, 1.54] for i in range(3)])
    states, _ = vm.rollout_batch(starts, refs, 80)
    for i in range(3):
        assert np.allclose(states[i], vm.rollout(starts[i], refs[i], 80).states, atol=1e-12)
