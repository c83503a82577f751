"""The autopilot's bumpless start: taking a flight over mid-way without stepping the fins."""

from __future__ import annotations

import numpy as np

from rksp.dynamics.autopilot import bumpless_integrators
from rksp.dynamics.maneuvers import cruise_state
from rksp.dynamics.model import euler_rates
from rksp.dynamics.simulator import NX, ClosedLoopSimulator


def test_a_bumpless_start_continues_a_steady_dive_without_a_rate_bump(
        sim: ClosedLoopSimulator) -> None:
    p = sim.params
    dive = np.array([0.3, 60.0, p.cruise_speed])       # turn a little, go 40 m deeper
    first = sim.rollout(sim.initial_state(cruise_state(20.0, p.cruise_speed)), dive, 300)
    k = 250                                            # 25 s in: a steady dive
    x, held = first.states[k], first.controls[k - 1]
    assert abs(np.degrees(x[4])) > 10.0
    empty = sim.initial_state(x)
    empty[NX:NX + 3] = held
    bumpless = empty.copy()
    bumpless[NX + 3:] = bumpless_integrators(x, held, p.cruise_speed, p, sim.gains)
    runs = {name: sim.rollout(s0, dive, 50) for name, s0 in
            (("empty", empty), ("bumpless", bumpless))}
    step = {name: np.abs(r.controls[0, :2] - held[:2]).max() for name, r in runs.items()}
    true_rest = first.states[k:k + 51]
    drift = {name: np.abs(r.states[:, 3:6] - true_rest[:, 3:6]).max()
             for name, r in runs.items()}
    # held fins stay where they were, and the true continuation is matched closely
    assert step["bumpless"] < 0.2 * step["empty"]
    assert drift["bumpless"] < min(np.radians(0.5), 0.3 * drift["empty"])
    pitch_rate = np.abs(euler_rates(*runs["bumpless"].states[:, [3, 4, 10, 11]].T)[0])
    assert pitch_rate.max() <= 1.05 * p.pitch_rate_max
