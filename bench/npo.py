"""NPO on the public static scenarios: pruning and multiple-shooting refinement.

Run: ``.venv/bin/python -m bench.npo`` (``--seeds 10 --time-budget 60``).

Prints per scenario and seed: duration and length of the RKP, pruned and
refined paths, IPOPT iterations and return status, build and solve time, and
acceptance (with the refinement status and reason when not refined); then
the summary against the goals of issue 4: refined duration <= 0.8 x RKP on
maze-like and narrow-passage, median solve time < 3 s, >= 95 % of
refinements accepted.
"""

from __future__ import annotations

import argparse

import numpy as np

from bench.rkp import _load
from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.outcome import RefineStatus
from rksp.planner.core.trajectory import PathFigures
from rksp.planner.pipeline import PlanStats, plan
from rksp.planner.rkp.planner import RKPSettings

STATIC = ("open-water", "narrow-passage", "maze-like", "unknown-static")


def _cell(value: float | int | None, spec: str) -> str:
    """``value`` formatted by ``spec``, or nan (right-aligned alike) when absent."""
    if value is None:
        width = "".join(c for c in spec.split(".")[0] if c.isdigit())
        return f"{'nan':>{width}}"
    return format(value, spec)


def _row(name: str, seed: int, st: PlanStats) -> str:
    """One table row of a refinement attempt."""
    ref, timings = st.refinement, st.timings
    rkp = st.rkp_path or PathFigures(float("nan"), float("nan"))
    pruned = st.pruned or PathFigures(float("nan"), float("nan"))
    refined = st.refined or PathFigures(float("nan"), float("nan"))
    accepted = ref.status.is_refined
    return (f"{name:15} {seed:>4} {rkp.duration_s:7.0f} {pruned.duration_s:8.0f}"
            f" {refined.duration_s:9.0f} {rkp.length_m:7.0f} {pruned.length_m:8.0f}"
            f" {refined.length_m:9.0f} {_cell(ref.ipopt_iterations, '5d')}"
            f" {_cell(timings.build_s, '7.2f')} {_cell(timings.solve_s, '7.2f')}"
            f"  {accepted} / {ref.ipopt_return}"
            + ("" if accepted else f" ({ref.status.value}: {ref.reason})"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--time-budget", type=float, default=60.0)
    parser.add_argument("--scenarios", default=",".join(STATIC))
    args = parser.parse_args()
    print(f"{'scenario':15} {'seed':>4} {'rkp s':>7} {'pruned s':>8} {'refined s':>9}"
          f" {'rkp m':>7} {'pruned m':>8} {'refined m':>9} {'iter':>5} {'build s':>7}"
          f" {'solve s':>7}  accepted / status")
    ratios: dict[str, list[float]] = {}
    solves: list[float] = []
    accepted, total = 0, 0
    flyable: list[bool] = []
    overruns: list[float] = []
    for name in args.scenarios.split(","):
        problem = _load(name)
        sim = ClosedLoopSimulator(problem.vehicle, current=problem.current)
        for seed in range(args.seeds):
            deadline = Deadline.after(args.time_budget)
            result = plan(problem, RKPSettings(seed=seed), deadline, True, sim)
            overruns.append(deadline.elapsed() - args.time_budget)
            st = result.stats
            if st.flyability is not None:
                flyable.append(st.flyability.passed)
                if not st.flyability.passed:
                    print(f"{name:15} {seed:>4}  NOT FLYABLE: {st.flyability.reason}")
            if result.refinement is RefineStatus.NO_PATH:
                print(f"{name:15} {seed:>4}  RKP {result.status.value}: {result.message}")
                continue
            total += 1
            accepted += result.refinement.is_refined
            if st.timings.solve_s is not None:
                solves.append(st.timings.solve_s)
            if st.refined is not None and st.rkp_path is not None:
                ratios.setdefault(name, []).append(st.refined.duration_s / st.rkp_path.duration_s)
            print(_row(name, seed, st), flush=True)
    print()
    for name, values in ratios.items():
        print(f"{name:15} refined / RKP duration: median {np.median(values):.3f},"
              f" max {np.max(values):.3f} over {len(values)} accepted refinements")
    if solves:
        print(f"median solve time {np.median(solves):.2f} s, p90 {np.percentile(solves, 90):.2f} s"
              f" over {len(solves)} solves")
    if total:
        print(f"accepted {accepted}/{total} = {100 * accepted / total:.0f} %")
    if flyable:
        print(f"returned plans passing the flyability check: {sum(flyable)}/{len(flyable)}")
    if overruns:
        over = np.asarray(overruns)
        print(f"time past the budget ({args.time_budget:g} s): p50 {np.median(over):+.2f} s,"
              f" p95 {np.percentile(over, 95):+.2f} s, max {over.max():+.2f} s"
              " (negative: done within it)")


if __name__ == "__main__":
    main()
