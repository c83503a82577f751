"""NPO on the public static scenarios: pruning and multiple-shooting refinement.

Run: ``.venv/bin/python -m bench.npo`` (``--seeds 10 --time-budget 60``).

Prints per scenario and seed: duration and length of the RKP, pruned and
refined paths, IPOPT iterations and status, build and solve time, and
acceptance; then the summary against the goals of issue 4: refined duration
<= 0.8 x RKP on maze-like and narrow-passage, median solve time < 3 s, >= 95 %
of refinements accepted.
"""

from __future__ import annotations

import argparse

import numpy as np
from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.planner.pipeline import plan
from rksp.planner.rkp.planner import RKPSettings

from bench.rkp import _load

STATIC = ("open-water", "narrow-passage", "maze-like", "unknown-static")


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
    solves, accepted, total = [], 0, 0
    for name in args.scenarios.split(","):
        problem = _load(name)
        sim = ClosedLoopSimulator(problem.vehicle)
        for seed in range(args.seeds):
            result = plan(problem, RKPSettings(seed=seed, time_budget=args.time_budget), True, sim)
            st = result.stats
            if "refinement" not in st:
                print(f"{name:15} {seed:>4}  RKP {result.status.value}: {result.message}")
                continue
            ref = st["refinement"]
            total += 1
            accepted += bool(ref["accepted"])
            solves.append(st["timings"]["solve_s"])
            refined = st.get("refined", {})
            if refined:
                ratios.setdefault(name, []).append(refined["duration_s"] / st["rkp"]["duration_s"])
            refined_s = refined.get("duration_s", float("nan"))
            print(f"{name:15} {seed:>4} {st['rkp']['duration_s']:7.0f}"
                  f" {st['pruned']['duration_s']:8.0f} {refined_s:9.0f}"
                  f" {st['rkp']['length_m']:7.0f} {st['pruned']['length_m']:8.0f}"
                  f" {refined.get('length_m', float('nan')):9.0f} {ref['ipopt_iterations']:5d}"
                  f" {st['timings']['build_s']:7.2f} {st['timings']['solve_s']:7.2f}"
                  f"  {ref['accepted']} / {ref['ipopt_status']}"
                  + ("" if ref["accepted"] else f" ({ref['reason']})"), flush=True)
    print()
    for name, values in ratios.items():
        print(f"{name:15} refined / RKP duration: median {np.median(values):.3f},"
              f" max {np.max(values):.3f} over {len(values)} accepted refinements")
    if solves:
        print(f"median solve time {np.median(solves):.2f} s, p90 {np.percentile(solves, 90):.2f} s"
              f" over {len(solves)} solves")
    if total:
        print(f"accepted {accepted}/{total} = {100 * accepted / total:.0f} %")


if __name__ == "__main__":
    main()
