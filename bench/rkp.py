"""RKP on every public scenario and several seeds.

Run: ``.venv/bin/python -m bench.rkp`` (``--seeds 10 --time-budget 30``;
``--scenarios maze-like,narrow-passage`` for a subset, ``--families`` for the
public scenarios and the harness's generated ones: forest, harbour, ridge,
clutter-10 ... clutter-10000; ``--unguided``: every seed also without the
sampling guide, ``guide_bias=0``; ``--no-run``: every seed also guided but
without the run along the guide first, ``guide_run=False``; each alternating
with the default, with the ratio of the medians).

Prints per scenario: success rate (EXACT within the budget), median and
p90 time to the first path, median offspring vertices (tree size, as in the
paper's Table 2) with Table 2's figure beside it, median path length and
duration.  Goals (issue 3): >= 9/10 seeds solved within 30 s everywhere;
median time to first path on maze-like < 5 s; fewer vertices than Table 2;
(issue 15) every seed solved within 30 s on every family, offspring vertices
under a tenth of Table 2's (maze-like < 885, narrow-passage < 633).
"""

from __future__ import annotations

import argparse

import numpy as np

from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.objective import Objective
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario
from rksp.planner.rkp.planner import RKPlanner, RKPResult, RKPSettings

#: offspring vertices reported in Table 2 of the seed paper (scenario 1-3)
TABLE2_VERTICES = {"maze-like": 8849, "narrow-passage": 6325, "unknown-static": 1257,
                   "dynamic": 2131}


#: the public scenarios
PUBLIC = ("open-water", "narrow-passage", "maze-like", "unknown-static", "dynamic")


def _load(name: str, objective: Objective | None = None) -> PlanningProblem:
    problem = build_problem(builtin_scenario(name), objective)
    if not isinstance(problem, PlanningProblem):
        raise SystemExit(f"{name}: {problem.message}")
    return problem


def _problem(name: str) -> PlanningProblem:
    if name in PUBLIC:
        return _load(name)
    from bench.harness.scenarios import problem  # the generated families
    return problem(name)


def _row(label: str, results: list[RKPResult], table2: int | None) -> tuple[str, float]:
    """The printed row of ``results`` and their median time to the first path (s)."""
    won = [r for r in results if r.status.is_success and r.stats.path is not None]
    times = [r.stats.planning_time_s for r in won]
    t50 = f"{np.median(times):7.2f}" if times else "      -"
    t90 = f"{np.percentile(times, 90):7.2f}" if times else "      -"
    lengths = [r.stats.path.length_m for r in won if r.stats.path is not None]
    durations = [r.stats.path.duration_s for r in won if r.stats.path is not None]
    return (f"{label:24} {len(won):>3}/{len(results):<3} {t50} {t90}"
            f" {np.median([r.stats.vertices for r in results]):9.0f}"
            f" {table2 if table2 else '-':>8} "
            f"{np.median(lengths) if lengths else float('nan'):9.0f}"
            f" {np.median(durations) if durations else float('nan'):10.0f}",
            float(np.median(times)) if times else float("nan"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--time-budget", type=float, default=30.0)
    parser.add_argument("--scenarios", default=",".join(PUBLIC))
    parser.add_argument("--families", action="store_true")
    parser.add_argument("--unguided", action="store_true")
    parser.add_argument("--no-run", action="store_true")
    args = parser.parse_args()
    names = args.scenarios.split(",")
    if args.families:
        from bench.harness.scenarios import GENERATED
        names = [*PUBLIC, *GENERATED]
    # the variants compared with the default settings, each alternating with it per seed
    variants = {label: change for label, change, chosen in (
        ("unguided", {"guide_bias": 0.0}, args.unguided),
        ("no run", {"guide_run": False}, args.no_run)) if chosen}
    print(f"{'scenario':24} {'solved':>7} {'t50 s':>7} {'t90 s':>7} {'vertices':>9}"
          f" {'Table 2':>8} {'length m':>9} {'duration s':>10}")
    for name in names:
        problem = _problem(name)
        sim = ClosedLoopSimulator(problem.vehicle, current=problem.current)
        runs: dict[str, list[RKPResult]] = {"default": [], **{k: [] for k in variants}}
        for seed in range(args.seeds):
            runs["default"].append(RKPlanner(problem, RKPSettings(seed=seed), sim).solve(
                Deadline.after(args.time_budget)))
            for label, change in variants.items():
                runs[label].append(RKPlanner(problem, RKPSettings(seed=seed, **change), sim)
                                   .solve(Deadline.after(args.time_budget)))
        line, t_default = _row(name, runs["default"], TABLE2_VERTICES.get(name))
        print(line, flush=True)
        for label in variants:
            line, t_other = _row(f"{name} ({label})", runs[label], TABLE2_VERTICES.get(name))
            print(f"{line}  default / {label} median time {t_default / t_other:.2f}",
                  flush=True)

if __name__ == "__main__":
    main()
