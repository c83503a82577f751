"""RKP on every public scenario and several seeds.

Run: ``.venv/bin/python -m bench.rkp`` (``--seeds 10 --time-budget 30``;
``--scenarios maze-like,narrow-passage`` for a subset).

Prints per scenario: success rate (EXACT within the budget), median and
p90 time to the first path, median offspring vertices (tree size, as in the
paper's Table 2) with Table 2's figure beside it, median path length and
duration.  Goals (issue 3): >= 9/10 seeds solved within 30 s everywhere;
median time to first path on maze-like < 5 s; fewer vertices than Table 2.
"""

from __future__ import annotations

import argparse

import numpy as np

from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.objective import Objective
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario
from rksp.planner.rkp.planner import RKPlanner, RKPSettings

#: offspring vertices reported in Table 2 of the seed paper (scenario 1-3)
TABLE2_VERTICES = {"maze-like": 8849, "narrow-passage": 6325, "unknown-static": 1257,
                   "dynamic": 2131}


def _load(name: str, objective: Objective | None = None) -> PlanningProblem:
    problem = build_problem(builtin_scenario(name), objective)
    if not isinstance(problem, PlanningProblem):
        raise SystemExit(f"{name}: {problem.message}")
    return problem


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--time-budget", type=float, default=30.0)
    parser.add_argument("--scenarios", default=",".join(
        ["open-water", "narrow-passage", "maze-like", "unknown-static", "dynamic"]))
    args = parser.parse_args()
    print(f"{'scenario':16} {'solved':>7} {'t50 s':>7} {'t90 s':>7} {'vertices':>9}"
          f" {'Table 2':>8} {'length m':>9} {'duration s':>10}")
    for name in args.scenarios.split(","):
        problem = _load(name)
        sim = ClosedLoopSimulator(problem.vehicle, current=problem.current)
        times, vertices, lengths, durations, solved = [], [], [], [], 0
        for seed in range(args.seeds):
            result = RKPlanner(problem, RKPSettings(seed=seed), sim).solve(
                Deadline.after(args.time_budget))
            vertices.append(result.stats.vertices)
            if result.status.is_success and result.stats.path is not None:
                solved += 1
                times.append(result.stats.planning_time_s)
                lengths.append(result.stats.path.length_m)
                durations.append(result.stats.path.duration_s)
        t50 = f"{np.median(times):7.2f}" if times else "      -"
        t90 = f"{np.percentile(times, 90):7.2f}" if times else "      -"
        table2 = TABLE2_VERTICES.get(name)
        print(f"{name:16} {solved:>3}/{args.seeds:<3} {t50} {t90} {np.median(vertices):9.0f}"
              f" {table2 if table2 else '-':>8} "
              f"{np.median(lengths) if lengths else float('nan'):9.0f}"
              f" {np.median(durations) if durations else float('nan'):10.0f}", flush=True)


if __name__ == "__main__":
    main()
