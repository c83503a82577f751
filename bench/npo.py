"""NPO on the public static scenarios (and the river case): pruning and refinement, per objective.

Run: ``.venv/bin/python -m bench.npo`` (``--seeds 10 --time-budget 60
--objectives cruise,min_time,min_energy``).

Prints per scenario, objective and seed: duration and length of the RKP,
pruned and refined paths, the refined plan's energy (J) and mean speed over
ground (m/s), IPOPT iterations and return status, build and solve time, and
acceptance (with the refinement status and reason when not refined); then
per scenario and objective the medians of duration, energy and mean speed,
and refined / pruned duration as flown and at equal speed (the length
ratio: what the refinement gains by a better path, not a faster motor; for
``cruise`` both fly the same speed, so the two agree), and the summary:
median solve time, acceptance, flyability, time past the budget.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field

import numpy as np

from bench.rkp import _load
from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.objective import parse_objective
from rksp.planner.core.outcome import RefineStatus, Rejection
from rksp.planner.core.trajectory import PathFigures
from rksp.planner.pipeline import PlanStats, plan
from rksp.planner.rkp.planner import RKPSettings

STATIC = ("open-water", "narrow-passage", "maze-like", "unknown-static", "river-crossing")


def _cell(value: float | int | None, spec: str) -> str:
    """``value`` formatted by ``spec``, or nan (right-aligned alike) when absent."""
    if value is None:
        width = "".join(c for c in spec.split(".")[0] if c.isdigit())
        return f"{'nan':>{width}}"
    return format(value, spec)


def _row(name: str, kind: str, seed: int, st: PlanStats) -> str:
    """One table row of a refinement attempt."""
    ref, timings = st.refinement, st.timings
    rkp = st.rkp_path or PathFigures(float("nan"), float("nan"))
    pruned = st.pruned or PathFigures(float("nan"), float("nan"))
    refined = st.refined or PathFigures(float("nan"), float("nan"))
    accepted = ref.status.is_refined
    return (f"{name:15} {kind:10} {seed:>4} {rkp.duration_s:7.0f} {pruned.duration_s:8.0f}"
            f" {refined.duration_s:9.0f} {rkp.length_m:7.0f} {pruned.length_m:8.0f}"
            f" {refined.length_m:9.0f} {_cell(st.energy_j, '8.0f')}"
            f" {_cell(st.mean_speed_mps, '6.3f')} {_cell(ref.ipopt_iterations, '5d')}"
            f" {_cell(timings.build_s, '7.2f')} {_cell(timings.solve_s, '7.2f')}"
            f"  {accepted} / {ref.ipopt_return}"
            + ("" if accepted else f" ({ref.status.value}: {ref.reason})"))


@dataclass
class Tally:
    """Per scenario and objective: the refined plans' figures and the ratios to pruned."""

    durations: list[float] = field(default_factory=list)
    energies: list[float] = field(default_factory=list)
    speeds: list[float] = field(default_factory=list)
    flown_ratio: list[float] = field(default_factory=list)
    equal_speed_ratio: list[float] = field(default_factory=list)

    def add(self, st: PlanStats) -> None:
        """Count a refined plan's figures."""
        if st.refined is None or st.pruned is None or st.energy_j is None:
            return
        self.durations.append(st.refined.duration_s)
        self.energies.append(st.energy_j)
        self.speeds.append(st.mean_speed_mps or float("nan"))
        self.flown_ratio.append(st.refined.duration_s / st.pruned.duration_s)
        self.equal_speed_ratio.append(st.refined.length_m / st.pruned.length_m)

    def line(self, name: str, kind: str) -> str:
        """The medians of one scenario and objective."""
        med = np.median
        return (f"{name:15} {kind:10} duration {med(self.durations):6.1f} s, energy"
                f" {med(self.energies):7.0f} J, mean speed {med(self.speeds):.3f} m/s;"
                f" refined / pruned duration {med(self.flown_ratio):.3f} as flown,"
                f" {med(self.equal_speed_ratio):.3f} at equal speed"
                f" ({len(self.durations)} refined)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--time-budget", type=float, default=60.0)
    parser.add_argument("--scenarios", default=",".join(STATIC))
    parser.add_argument("--objectives", default="cruise,min_time,min_energy")
    args = parser.parse_args()
    print(f"{'scenario':15} {'objective':10} {'seed':>4} {'rkp s':>7} {'pruned s':>8}"
          f" {'refined s':>9} {'rkp m':>7} {'pruned m':>8} {'refined m':>9} {'energy J':>8}"
          f" {'m/s':>6} {'iter':>5} {'build s':>7} {'solve s':>7}  accepted / status")
    tallies: dict[tuple[str, str], Tally] = {}
    solves: list[float] = []
    accepted, total = 0, 0
    flyable: list[bool] = []
    overruns: list[float] = []
    for name in args.scenarios.split(","):
        for kind in args.objectives.split(","):
            objective = parse_objective(kind)
            if isinstance(objective, Rejection):
                raise SystemExit(f"--objectives: {objective.message}")
            problem = _load(name, objective)
            sim = ClosedLoopSimulator(problem.vehicle, current=problem.current)
            tally = tallies.setdefault((name, kind), Tally())
            for seed in range(args.seeds):
                deadline = Deadline.after(args.time_budget)
                result = plan(problem, RKPSettings(seed=seed), deadline, True, sim)
                overruns.append(deadline.elapsed() - args.time_budget)
                st = result.stats
                if st.flyability is not None:
                    flyable.append(st.flyability.passed)
                    if not st.flyability.passed:
                        print(f"{name:15} {kind:10} {seed:>4}  NOT FLYABLE:"
                              f" {st.flyability.reason}")
                if result.refinement is RefineStatus.NO_PATH:
                    print(f"{name:15} {kind:10} {seed:>4}  RKP {result.status.value}:"
                          f" {result.message}")
                    continue
                total += 1
                accepted += result.refinement.is_refined
                if st.timings.solve_s is not None:
                    solves.append(st.timings.solve_s)
                if result.refinement.is_refined:
                    tally.add(st)
                print(_row(name, kind, seed, st), flush=True)
    print()
    for (name, kind), tally in tallies.items():
        if tally.durations:
            print(tally.line(name, kind))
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
