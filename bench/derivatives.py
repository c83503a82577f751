"""NPO's compiled interval derivatives against CasADi's automatic ones, same paths.

Run: ``.venv/bin/python -m bench.derivatives`` (``--scenarios``, ``--seeds``,
``--objective``).

For each scenario and seed, RKP plans and NPO prunes once; the same pruned
path is then refined twice, alternately first, by IPOPT with the compiled
interval derivatives (:mod:`rksp.planner.npo.derivatives`, the default) and
with CasADi's automatic derivatives of the same NLP (the reference).  Each
solver is built before it is timed.  Prints per case: shooting intervals,
IPOPT iterations, solve and whole-refinement time (build excluded, certificate
included), the refined duration of both; then the median ratio of the solve
times and how many pairs ended with the same status and optimum (optimised
durations within 1e-6 of each other, relative, plus 1 ms).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bench.rkp import _load
from rksp.dynamics.simulator import NX, ClosedLoopSimulator
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.objective import parse_objective
from rksp.planner.core.outcome import Rejection
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.npo.prune import prune
from rksp.planner.npo.refine import Refinement, node_count, ocp_shape, refine
from rksp.planner.npo.solver_cache import ocp_for
from rksp.planner.pipeline import _as_plan
from rksp.planner.rkp.planner import RKPlanner, RKPSettings


def _timed(problem: PlanningProblem, warm: Trajectory, u_start: np.ndarray, compiled: bool,
           budget: float) -> tuple[Refinement, float]:
    ocp_for(ocp_shape(problem, node_count(warm.duration), compiled))   # built, not timed
    started = time.perf_counter()
    result = refine(problem, warm, u_start, Deadline.after(budget),
                    compiled_derivatives=compiled)
    return result, time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", default="open-water,narrow-passage,maze-like")
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--objective", default="cruise")
    parser.add_argument("--time-budget", type=float, default=240.0)
    args = parser.parse_args()
    objective = parse_objective(args.objective)
    if isinstance(objective, Rejection):
        raise SystemExit(f"--objective: {objective.message}")
    print(f"{'scenario':15} {'seed':>4} {'N':>4}  {'it':>7}  {'solve s compiled / casadi':>26}"
          f"  {'refine s':>13}  {'duration s':>19}  status")
    ratios, same = [], []
    for name in args.scenarios.split(","):
        problem = _load(name, objective)
        sim = ClosedLoopSimulator(problem.vehicle, current=problem.current)
        for seed in range(args.seeds):
            rkp = RKPlanner(problem, RKPSettings(seed=seed), sim).solve(Deadline.after(60.0))
            if rkp.trajectory is None or rkp.waypoints is None or not rkp.status.is_success:
                print(f"{name:15} {seed:>4}  RKP {rkp.status.value}")
                continue
            path, _ = prune(problem, rkp.trajectory, rkp.waypoints, Deadline.after(60.0))
            warm, _ = _as_plan(path, sim.dt)
            u_start = sim.initial_state(problem.start_state)[NX:NX + 3]
            order = (True, False) if seed % 2 == 0 else (False, True)
            runs = {c: _timed(problem, warm, u_start, c, args.time_budget) for c in order}
            (ours, ours_s), (theirs, theirs_s) = runs[True], runs[False]
            a, b = ours.stats, theirs.stats
            ratios.append((a.solve_s or np.nan) / (b.solve_s or np.nan))
            same.append(a.status == b.status and (
                a.optimised_duration_s is None or b.optimised_duration_s is None
                or abs(a.optimised_duration_s - b.optimised_duration_s)
                <= 1e-6 * b.optimised_duration_s + 1e-3))
            print(f"{name:15} {seed:>4} {a.nodes:>4}"
                  f"  {a.ipopt_iterations:>3}/{b.ipopt_iterations:<3}"
                  f"  {a.solve_s:>12.2f} / {b.solve_s:<11.2f}  {ours_s:>5.2f} / {theirs_s:<5.2f}"
                  f"  {a.optimised_duration_s} / {b.optimised_duration_s}"
                  f"  {a.status.value}/{b.status.value}", flush=True)
    if ratios:
        print(f"\nsolve time compiled / casadi: median {np.nanmedian(ratios):.3f}"
              f" (min {np.nanmin(ratios):.3f}, max {np.nanmax(ratios):.3f}) over {len(ratios)}"
              f" paths; same status and optimum: {sum(same)} of {len(same)}")


if __name__ == "__main__":
    main()
