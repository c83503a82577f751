"""The river case: a plan that knows the current against one made in still water and flown in it.

Run: ``.venv/bin/python -m bench.river`` (``--seeds 3``, ``--objectives min_time,cruise``).

The built-in ``river-crossing`` scenario: a 500 m lane north across a band
flowing east at 0.5 m/s.  Per objective and seed, the *aware* plan is planned
(RKP + NPO) in the current; the *unaware* plan is planned on the same
scenario without its current and then flown in the current by the same LQR
tracker the certificate and the mission plant use, from the same start.
Printed: each one's arrival in the goal ball (s), energy up to it (J), the
unaware flight's largest cross-track deviation from its plan (m), and the
gain of knowing the current (unaware / aware arrival and energy).
"""

from __future__ import annotations

import argparse
import copy
from dataclasses import dataclass

import numpy as np

from rksp.dynamics.actuators import trimmed
from rksp.dynamics.tracking import track_reference
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.energy import energy_figures
from rksp.planner.core.objective import Objective, parse_objective
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.pipeline import PlanResult, plan
from rksp.planner.rkp.planner import RKPSettings

SCENARIO = "river-crossing"


@dataclass(frozen=True)
class Arrival:
    """A flight's arrival in the goal ball (s, None if it never entered) and its energy (J)
    up to then (or to its end)."""

    eta_s: float | None
    energy_j: float
    max_deviation_m: float = 0.0


def problems(objective: Objective) -> tuple[PlanningProblem, PlanningProblem]:
    """The river scenario with its current, and the same without it."""
    raw = builtin_scenario(SCENARIO)
    still = copy.deepcopy(raw)
    del still["current"]
    aware, unaware = build_problem(raw, objective), build_problem(still, objective)
    assert isinstance(aware, PlanningProblem) and isinstance(unaware, PlanningProblem)
    return aware, unaware


def arrival(problem: PlanningProblem, flight: Trajectory, deviation: float = 0.0) -> Arrival:
    """When ``flight`` enters ``problem``'s goal ball and its energy to then in the current."""
    inside = np.nonzero(problem.goal.reached(flight.states))[0]
    end = int(inside[0]) if len(inside) else len(flight.t) - 1
    cut = Trajectory(flight.t[:end + 1], flight.states[:end + 1], flight.controls[:end + 1])
    energy = energy_figures(cut, problem.vehicle.hotel_power, problem.current)
    return Arrival(float(flight.t[end]) if len(inside) else None, energy.energy_j, deviation)


def fly_in_current(problem: PlanningProblem, planned: Trajectory) -> Arrival:
    """``planned`` flown in ``problem``'s current by the LQR tracker from its start."""
    x0 = planned.states[0]
    flown, applied = track_reference(problem.vehicle, x0, trimmed(problem.vehicle, x0,
                                                                  problem.current),
                                     planned.t, planned.states, planned.controls,
                                     current=problem.current)
    flight = Trajectory(planned.t, flown, np.vstack([applied, applied[-1:]]))
    deviation = float(np.linalg.norm(flown[:, :2] - planned.states[:, :2], axis=1).max())
    return arrival(problem, flight, deviation)


def compare(kind: str, seed: int, budget: float = 60.0) -> tuple[Arrival, Arrival, PlanResult]:
    """The aware plan's arrival and the unaware plan's, flown in the current."""
    objective = parse_objective(kind)
    assert isinstance(objective, Objective)
    aware_problem, unaware_problem = problems(objective)
    aware = plan(aware_problem, RKPSettings(seed=seed), Deadline.after(budget))
    unaware = plan(unaware_problem, RKPSettings(seed=seed), Deadline.after(budget))
    assert aware.trajectory is not None and unaware.trajectory is not None
    return (arrival(aware_problem, aware.trajectory),
            fly_in_current(aware_problem, unaware.trajectory), aware)


def _cell(value: float | None, spec: str) -> str:
    return format(value, spec) if value is not None else f"{'never':>{spec.split('.')[0]}}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--objectives", default="min_time,cruise,min_energy")
    args = parser.parse_args()
    print(f"{'objective':10} {'seed':>4} {'aware s':>8} {'aware J':>8} {'refined':>10}"
          f" {'unaware s':>9} {'unaware J':>9} {'dev m':>6} {'time x':>7} {'energy x':>8}")
    for kind in args.objectives.split(","):
        for seed in range(args.seeds):
            aware, unaware, result = compare(kind, seed)
            time_ratio = (None if aware.eta_s is None or unaware.eta_s is None
                          else unaware.eta_s / aware.eta_s)
            print(f"{kind:10} {seed:>4} {_cell(aware.eta_s, '8.1f')} {aware.energy_j:8.0f}"
                  f" {result.refinement.value:>10} {_cell(unaware.eta_s, '9.1f')}"
                  f" {unaware.energy_j:9.0f} {unaware.max_deviation_m:6.1f}"
                  f" {_cell(time_ratio, '7.3f')} {unaware.energy_j / aware.energy_j:8.3f}")


if __name__ == "__main__":
    main()
