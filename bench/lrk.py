"""LRK: re-plan latency by method and trigger, refinement, and missions flown without collision.

Run: ``.venv/bin/python -m bench.lrk`` (``--seeds 10``, ``--budget 2``, ``--repeat 1``:
the whole set flown that many times, figures over all runs plus each run's p95).  Flies the
``unknown-static`` (refined initial plans) and ``dynamic`` (unrefined initial
plans, at the cruise speed the moving obstacles are timed for) missions with
re-planning in process; prints, per method and per trigger kind, the time
to a safe repaired plan (``plan_ms``: the method's answer, before any NPO
refinement of the new section) and the whole call's latency (with the
refinement, which runs while budget is left), p50 / p95 / max; the
refinement's outcome and the refined/unrefined section duration; and the
missions that reached the goal with the executed path clear of every
obstacle (hidden and moving ones included, at the sample's time), checked
with the FCL checker and the space-time distance; and the share of re-planned
plans and of executed flights that pass the flyability check.  Goals (issue 5): p95
time to a repaired plan by method 1 < 100 ms; 100 % collision-free missions.
"""

from __future__ import annotations

import argparse
from collections import defaultdict

import numpy as np

from bench.rkp import _load
from rksp.mission.flight import MissionResult, MissionStatus, fly_mission
from rksp.mission.interface import InProcessPlanner
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.validity import MovingObstacle, ValidityChecker, space_time_gaps
from rksp.planner.lrk.update import SectionRefinement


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
    words = trigger.split(" ")
    return " ".join(words[:2]) if words[0] in ("unknown", "moving") else trigger


def _table(title: str, table: dict[str, list[float]]) -> None:
    print(f"{title:44} {'n':>4} {'p50':>8} {'p95':>8} {'max':>8}")
    for key, values in sorted(table.items()):
        v = np.asarray(values)
        print(f"  {key:42} {len(v):4d} {np.median(v):8.1f} {np.percentile(v, 95):8.1f}"
              f" {v.max():8.1f}")
    print()


def _refinements(entries: list[SectionRefinement]) -> None:
    done = [e for e in entries if e.solve_ms is not None]
    accepted = [e for e in done if e.status.is_refined and e.after_s is not None]
    reasons: dict[str, int] = defaultdict(int)
    for e in entries:
        if not e.status.is_refined:
            reasons[f"{e.status.value}: {e.reason}"] += 1
    print(f"section refinement: {len(entries)} sections, {len(done)} solved by IPOPT,"
          f" {len(accepted)} accepted")
    if accepted:
        ratio = np.array([e.after_s / e.before_s for e in accepted if e.after_s is not None])
        solve = np.array([e.solve_ms for e in done if e.solve_ms is not None])
        print(f"  refined/unrefined section duration: median {np.median(ratio):.3f},"
              f" max {ratio.max():.3f}; IPOPT solve p50 {np.median(solve):.0f} ms,"
              f" p95 {np.percentile(solve, 95):.0f} ms")
    for reason, count in sorted(reasons.items()):
        print(f"  not refined ({count}): {reason}")
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--budget", type=float, default=2.0, help="re-plan budget (s)")
    parser.add_argument("--repeat", type=int, default=1, help="runs of the whole set")
    args = parser.parse_args()
    plan_ms: dict[str, list[float]] = defaultdict(list)
    call_ms: dict[str, list[float]] = defaultdict(list)
    by_trigger: dict[str, list[float]] = defaultdict(list)
    outcomes: dict[str, int] = defaultdict(int)
    refinements: list[SectionRefinement] = []
    executed_flyable: list[bool] = []
    plans_flyable: list[bool] = []
    per_run: list[float] = []
    for run in range(args.repeat):
        first = len(plan_ms.get("local_kinodynamic_planning", []))
        for name, refine in (("unknown-static", True), ("dynamic", False)):
            problem = _load(name)
            reached = safe = 0
            for seed in range(args.seeds):
                planner = InProcessPlanner(problem, replan_budget=args.budget, refine=refine)
                mission = fly_mission(problem, planner, seed)
                ok = mission.status is MissionStatus.REACHED
                report = mission.stats.flyability
                executed_flyable.append(report is not None and report.passed)
                plans_flyable.extend(r.flyable for r in mission.replans
                                     if r.flyable is not None)
                clear = ok and collision_free(problem, mission)
                reached += ok
                safe += clear
                for r in mission.replans:
                    method = r.method.value if r.method else "check only (STILL_VALID)"
                    call_ms[method].append(r.latency_ms)
                    if r.plan_ms is not None:
                        plan_ms[method].append(r.plan_ms)
                    by_trigger[_kind(r.trigger)].append(r.latency_ms)
                    outcomes[f"{method}: {r.status.value}"] += 1
                    if r.refinement is not None:
                        refinements.append(r.refinement)
                print(f"run {run} {name:15} seed {seed}: {mission.status.value:11}"
                      f" collision-free {clear}, {len(mission.replans)} re-plan calls"
                      + (f" ({mission.stats.reason})" if mission.stats.reason else ""),
                      flush=True)
            print(f"run {run} {name}: {safe}/{args.seeds} missions reached the goal"
                  f" collision-free ({reached} reached)\n")
        # .get: indexing the defaultdict would add an empty entry when no call used it
        this_run = plan_ms.get("local_kinodynamic_planning", [])[first:]
        if this_run:
            per_run.append(float(np.percentile(this_run, 95)))
    if per_run:
        print("method 1, time to a safe repaired plan, p95 of each run (ms): "
              + ", ".join(f"{v:.1f}" for v in per_run) + "\n")
    _table("time to a safe repaired plan, ms", plan_ms)
    _table("whole call (with section refinement), ms", call_ms)
    _table("whole call by trigger, ms", by_trigger)
    _refinements(refinements)
    for key, count in sorted(outcomes.items()):
        print(f"{key}: {count}")
    print(f"\nre-planned plans passing the flyability check: {sum(plans_flyable)}"
          f"/{len(plans_flyable)}; executed flights passing it (against the true world):"
          f" {sum(executed_flyable)}/{len(executed_flyable)}")


if __name__ == "__main__":
    main()
