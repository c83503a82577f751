"""LRK with and without the autopilot's detour, on the service bench's re-plan pattern.

Run: ``.venv/bin/python -m bench.detour`` (``--seeds 0-6``, ``--rounds 10``, ``--budget 2``).

For each seed, an open-water plan (RKP + NPO, 30 s budget); then ``--rounds`` re-plans,
one every 15 s of mission time from t = 60 s, each adding a sphere of 10 m radius on the
current plan 90 s ahead of the call (the spheres accumulate, as in ``bench.service``),
each re-planning the plan the previous call returned.  Both variants fly the same
seeds in process, one call at a time: ``Replanner(..., detour=True)`` (the default) and
``detour=False`` (the seed's four methods alone).  Prints, per variant, the outcomes
by method and the calls' latency (p50 / p95 / max, ms).
"""

from __future__ import annotations

import argparse
import time
from collections import Counter

import numpy as np

from bench.rkp import _load
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.lrk.replanner import Replanner
from rksp.planner.lrk.update import ObstacleUpdate, ReplanStatus
from rksp.planner.pipeline import plan
from rksp.planner.rkp.planner import RKPSettings

#: the pattern: first call (s), the sphere's lead ahead of the call (s), the step (s)
T0_S, LEAD_S, STEP_S, RADIUS_M = 60.0, 90.0, 15.0, 10.0


def _seeds(text: str) -> list[int]:
    low, _, high = text.partition("-")
    return list(range(int(low), int(high or low) + 1))


def _series(problem: PlanningProblem, start: Trajectory, seed: int, rounds: int,
            budget: float, detour: bool) -> tuple[Counter[str], list[float]]:
    """One seed's re-plans: the outcomes by ``status/method`` and the latencies (ms)."""
    replanner = Replanner(problem, budget=budget, refine=False, detour=detour)
    trajectory, version, spheres = start, 2, []
    outcomes: Counter[str] = Counter()
    latencies = []
    for k in range(rounds):
        t = T0_S + STEP_S * k
        i = min(int(np.searchsorted(trajectory.t, t + LEAD_S)), len(trajectory.t) - 1)
        spheres.append(Obstacle(f"s{seed}-{k}", "sphere", trajectory.states[i, :3].copy(),
                                radius=RADIUS_M))
        began = time.perf_counter()
        result = replanner.replan(trajectory, version, t, ObstacleUpdate(static=tuple(spheres)))
        latencies.append(1000.0 * (time.perf_counter() - began))
        method = result.method.value if result.method else "-"
        outcomes[f"{result.status.value}/{method}"] += 1
        if result.status is not ReplanStatus.STILL_VALID:
            trajectory, version = result.trajectory, result.version
    return outcomes, latencies


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0-6", help="plan seeds, a range (default 0-6)")
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--budget", type=float, default=2.0, help="s per re-plan")
    args = parser.parse_args()
    problem = _load("open-water")
    plans = {}
    for seed in _seeds(args.seeds):
        result = plan(problem, RKPSettings(seed=seed), Deadline.after(30.0), refine=True)
        if result.trajectory is None:
            raise SystemExit(f"open-water seed {seed}: {result.status.value}")
        plans[seed] = result.trajectory
    for detour in (True, False):
        outcomes: Counter[str] = Counter()
        latencies: list[float] = []
        for seed, start in plans.items():
            found, taken = _series(problem, start, seed, args.rounds, args.budget, detour)
            outcomes += found
            latencies += taken
        ms = np.asarray(latencies)
        repaired = sum(v for k, v in outcomes.items() if k.startswith("REPLANNED"))
        print(f"detour {'on ' if detour else 'off'}: {repaired} of {len(ms)} REPLANNED;"
              f" latency p50 {np.median(ms):.0f} ms, p95 {np.percentile(ms, 95):.0f} ms,"
              f" max {ms.max():.0f} ms")
        for key, count in sorted(outcomes.items()):
            print(f"  {key:48} {count:3d}")


if __name__ == "__main__":
    main()
