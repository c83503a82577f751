"""LRK: re-plan latency by method and trigger, and missions flown without collision.

Run: ``.venv/bin/python -m bench.lrk`` (``--seeds 10``).  Flies the
``unknown-static`` (refined plans) and ``dynamic`` (unrefined plans, at the
cruise speed the moving obstacles are timed for) missions; prints the
re-plan latency p50 / p95 / max per method and per trigger kind, the outcome
counts, and the missions that reached the goal with the executed path clear
of every obstacle (hidden and moving ones included, at the sample's time),
checked with the FCL checker and the space-time distance.  Goals (issue 5):
p95 latency of method 1 < 100 ms; 100 % collision-free missions.
"""

from __future__ import annotations

import argparse
from collections import defaultdict

import numpy as np

from bench.rkp import _load
from planner.mission import InProcessPlanner, MissionResult, fly_mission
from planner.moving import MovingObstacle, space_time_gaps
from planner.problem import PlanningProblem
from planner.validity import ValidityChecker


def collision_free(problem: PlanningProblem, mission: MissionResult) -> bool:
    """Clearance from every known, hidden and moving obstacle along the executed path."""
    sc = problem.scenario
    checker = ValidityChecker([*sc.obstacles, *sc.unknown_obstacles], sc.clearance,
                              sc.bounds_min, sc.bounds_max)
    positions = mission.states[:, :3]
    if checker.valid_prefix(positions) < len(positions):
        return False
    for ob in sc.moving_obstacles:
        gaps = space_time_gaps(mission.t, positions, MovingObstacle(ob, 0.0), growth=0.0)
        if gaps.min() < sc.clearance:
            return False
    return True


def _kind(trigger: str) -> str:
    return trigger.split(" ")[0] + " " + trigger.split(" ")[1] if " " in trigger else trigger


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    args = parser.parse_args()
    latency: dict[str, list[float]] = defaultdict(list)
    by_trigger: dict[str, list[float]] = defaultdict(list)
    outcomes: dict[str, int] = defaultdict(int)
    for name, refine in (("unknown-static", True), ("dynamic", False)):
        problem = _load(name)
        reached = safe = 0
        for seed in range(args.seeds):
            mission = fly_mission(problem, InProcessPlanner(problem, refine=refine), seed)
            ok = mission.status == "REACHED"
            clear = ok and collision_free(problem, mission)
            reached += ok
            safe += clear
            for r in mission.replans:
                method = r["method"] or "check only (STILL_VALID)"
                latency[method].append(r["latency_ms"])
                by_trigger[_kind(r["trigger"])].append(r["latency_ms"])
                outcomes[f"{method}: {r['status']}"] += 1
            print(f"{name:15} seed {seed}: {mission.status:11} collision-free {clear},"
                  f" {len(mission.replans)} re-plan calls"
                  + (f" ({mission.stats['reason']})" if "reason" in mission.stats else ""),
                  flush=True)
        print(f"{name}: {safe}/{args.seeds} missions reached the goal collision-free"
              f" ({reached} reached)\n")
    print(f"{'latency ms':40} {'n':>4} {'p50':>8} {'p95':>8} {'max':>8}")
    for table in (latency, by_trigger):
        for key, values in sorted(table.items()):
            v = np.asarray(values)
            print(f"{key:40} {len(v):4d} {np.median(v):8.1f} {np.percentile(v, 95):8.1f}"
                  f" {v.max():8.1f}")
        print()
    for key, count in sorted(outcomes.items()):
        print(f"{key}: {count}")


if __name__ == "__main__":
    main()
