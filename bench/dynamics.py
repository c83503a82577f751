"""Closed-loop model steps per second: CasADi rollouts against a plain-numpy loop.

Run: ``.venv/bin/python -m bench.dynamics`` (options: ``--seconds``).

Prints, in one run on this machine:
- closed-loop RK4 steps/s (autopilot + actuators + 6-DOF model, compiled C)
  for one rollout and for a batch of rollouts, one thread;
- open-loop RK4 steps/s of the same model on the CasADi VM and in plain numpy
  (:mod:`dynamics.reference_numpy`), and their ratios.
The numpy baseline flies the vehicle only (no autopilot), which favours it.
Goal (issue 2): >= 100,000 closed-loop steps/s on one core.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import numpy as np

from rksp.dynamics import reference_numpy
from rksp.dynamics.maneuvers import cruise_state
from rksp.dynamics.simulator import ClosedLoopSimulator


def _rate(work: Callable[[], int], seconds: float) -> float:
    """Steps per second of ``work`` (which returns the steps it did), repeated for ``seconds``."""
    work()  # warm-up: builds mapaccum/map functions
    steps, started = 0, time.perf_counter()
    while time.perf_counter() - started < seconds:
        steps += work()
    return steps / (time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="time per measurement")
    args = parser.parse_args()

    sim = ClosedLoopSimulator()
    p = sim.params
    s0 = sim.initial_state(cruise_state(30.0, p.cruise_speed))
    reference = np.array([1.0, 40.0, p.cruise_speed])
    batch, horizon = 64, 200
    starts = np.tile(s0, (batch, 1))
    references = np.tile(reference, (batch, 1))
    references[:, 0] = np.linspace(-0.5, 0.5, batch)
    controls = np.tile([0.05, -0.02, 10.0], (2000, 1))
    x0 = s0[:12]

    def single() -> int:
        sim.rollout(s0, reference, 2000)
        return 2000

    def batched() -> int:
        sim.rollout_batch(starts, references, horizon)
        return batch * horizon

    def casadi_open() -> int:
        sim.open_loop(x0, controls)
        return len(controls)

    def numpy_open() -> int:
        x = x0.copy()
        for k in range(200):
            x = reference_numpy.rk4_step(x, controls[k], sim.dt, p)
        return 200

    closed_single = _rate(single, args.seconds)
    closed_batch = _rate(batched, args.seconds)
    open_casadi = _rate(casadi_open, args.seconds)
    open_numpy = _rate(numpy_open, args.seconds)
    print(f"machine: {os.cpu_count()} cores; dt = {sim.dt} s, RK4, {sim.substeps} substep(s)")
    print(f"closed-loop, one rollout of 2000 steps (1 thread): {closed_single:12,.0f} steps/s")
    print(f"closed-loop, batch {batch} x {horizon} steps ({sim.backend}):   "
          f"{closed_batch:12,.0f} steps/s")
    print(f"open-loop CasADi VM RK4:                            {open_casadi:12,.0f} steps/s")
    print(f"open-loop plain numpy RK4 (same model):             {open_numpy:12,.0f} steps/s")
    ratio = closed_single / open_numpy
    print(f"ratio closed-loop CasADi / open-loop numpy:         {ratio:12.1f}x")
    print(f"ratio open-loop CasADi / open-loop numpy:           {open_casadi / open_numpy:12.1f}x")
    verdict = "met" if closed_single >= 100_000 else "NOT met"
    print(f"goal >= 100,000 closed-loop steps/s on one core: {verdict}")


if __name__ == "__main__":
    main()
