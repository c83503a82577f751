"""``rksp simulate``: fly a mission (plan, sense, re-plan), against the planner in this
process or through a server.

The mission loop (:func:`rksp.mission.flight.fly_mission`) talks to a
:class:`~rksp.mission.interface.PlannerInterface`: the library's
:class:`~rksp.mission.interface.InProcessPlanner`, or with ``--server URL`` the
service's :class:`~rksp.service.remote.RemotePlanner`.  The simulated world (the
vehicle, the sonar, the hidden and moving obstacles) is always this process's; only
the planning moves.  The run file (``-o``) is the mission's JSON with its
``scenario`` and plot extras (:func:`rksp.service.plot_document.mission_document`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rksp.mission.flight import MissionResult, MissionStatus, ReplanRecord, fly_mission
from rksp.mission.interface import InitialPlan, InProcessPlanner, PlannerInterface
from rksp.planner.core.objective import ObjectiveKind
from rksp.planner.core.outcome import Rejection, ReplanStatus
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.trajectory import Trajectory, json_value
from rksp.planner.lrk.update import ObstacleUpdate, ReplanResult
from rksp.service.cli_common import (
    EXIT_NOT_REACHED,
    EXIT_OK,
    CliError,
    planner_client,
    read_scenario,
    write_json,
)
from rksp.service.cli_plan import flyability_line, problem_of
from rksp.service.cli_progress import Display, stderr_console

#: s, the in-process re-plan budget when none is given (the service's default too)
DEFAULT_REPLAN_BUDGET_S = 2.0


@dataclass(frozen=True)
class MissionArgs:
    """What ``rksp simulate`` was asked: the scenario, the initial plan's seed, budget
    (s) and refinement, one re-plan's budget (s; None: the default, or the server's),
    the objective options, the run file, the plot, and no progress display."""

    scenario: str
    seed: int = 0
    time_budget: float = 30.0
    replan_budget: float | None = None
    refine: bool = True
    objective: ObjectiveKind | None = None
    speed: float | None = None
    arrive_by: float | None = None
    output: Path | None = None
    plot: Path | None = None
    quiet: bool = False


class _Told:
    """A :class:`PlannerInterface` that says on the display what the planner does."""

    def __init__(self, planner: PlannerInterface, display: Display) -> None:
        self.planner, self.display, self.calls = planner, display, 0

    def plan(self, seed: int) -> InitialPlan | Rejection:
        self.display.show("planning the initial path")
        initial = self.planner.plan(seed)
        if isinstance(initial, InitialPlan):
            self.display.note(f"initial plan: {initial.path_length_m:.0f} m,"
                              f" {initial.offspring_vertices} vertices")
            self.display.show("flying")
        return initial

    def replan(self, trajectory: Trajectory, version: int, t_now: float,
               update: ObstacleUpdate) -> ReplanResult:
        self.calls += 1
        self.display.show(f"t={t_now:.0f} s: re-plan {self.calls}")
        result = self.planner.replan(trajectory, version, t_now, update)
        if result.status is not ReplanStatus.STILL_VALID:
            self.display.note(f"t={t_now:.0f} s: {result.status.value}"
                              f" ({result.method.value if result.method else 'no method'})")
        self.display.show(f"flying (re-plan {self.calls}: {result.status.value})")
        return result


def in_process_planner(problem: PlanningProblem, replan_budget: float, refine: bool,
                       plan_budget: float) -> InProcessPlanner:
    """The library's planner: RKP (+ NPO when ``refine``) within ``plan_budget`` s, LRK
    within ``replan_budget`` s per call (its new sections refined only when ``refine``,
    as the service does)."""
    return InProcessPlanner(problem, replan_budget=replan_budget, refine=refine,
                            plan_budget=plan_budget)


def fly(args: MissionArgs, raw: Any, problem: PlanningProblem, server: str | None,
        api_key: str | None) -> MissionResult:
    """The mission of ``problem``, planned in process or through ``server``."""
    display = Display(stderr_console(args.quiet), "planning the initial path")
    if server is None:
        planner = in_process_planner(problem, args.replan_budget or DEFAULT_REPLAN_BUDGET_S,
                                     args.refine, args.time_budget)
        with display:
            return fly_mission(problem, _Told(planner, display), args.seed)
    if args.replan_budget is not None:
        raise CliError("--replan-budget is an in-process option: the server's"
                       " RKSP_REPLAN_BUDGET_S sets its re-plan budget")
    from rksp.service.remote import RemotePlanner

    options = {"objective": (args.objective or ObjectiveKind.CRUISE).value,
               "speed": args.speed, "arrive_by_s": args.arrive_by}
    with planner_client(server, api_key) as client, display:
        remote = RemotePlanner(client, raw, problem, refine=args.refine,
                               time_budget_s=args.time_budget, options=options)
        return fly_mission(problem, _Told(remote, display), args.seed)


def run_simulate(args: MissionArgs, server: str | None = None,
                 api_key: str | None = None) -> int:
    """``rksp simulate``: fly, write the run file and the plot, print the summary; the
    exit code (0 reached, 1 not, 2 refused)."""
    raw = read_scenario(args.scenario)
    problem = problem_of(raw, args.objective, args.speed, args.arrive_by)
    if not isinstance(problem, PlanningProblem):
        raise CliError(f"{(problem.status.value if problem.status else 'INVALID_PROBLEM')}:"
                       f" {problem.message}")
    mission = fly(args, raw, problem, server, api_key)
    if args.output is not None:
        from rksp.service.plot_document import mission_document

        write_json(mission_document(raw, mission), args.output)
    if args.plot is not None:
        from rksp.service.plots import plot_mission

        plot_mission(args.plot, problem.scenario, mission)
    for line in mission_lines(mission):
        print(line)
    return EXIT_OK if mission.status is MissionStatus.REACHED else EXIT_NOT_REACHED


def mission_lines(mission: MissionResult) -> list[str]:
    """The summary of a mission: outcome, re-plans, the executed flight's check, and
    every re-plan that changed the plan."""
    stats = mission.stats
    lines = [f"{mission.status.value}: {len(mission.replans)} re-plan calls,"
             f" {stats.replanned_local_paths} local paths re-planned,"
             f" {stats.duration_s:.0f} s flown" + (f" ({stats.reason})" if stats.reason else "")]
    if stats.flyability is not None:
        lines.append(f"executed flight {flyability_line(json_value(stats.flyability))}")
    for r in mission.replans:
        if r.status is not ReplanStatus.STILL_VALID:
            lines.append(f"  t={r.t:.0f} s {r.trigger}: {r.status.value} ({replan_line(r)})")
    return lines


def replan_line(r: ReplanRecord) -> str:
    """Method, timings and the section refinement's outcome of one re-plan."""
    line = f"{r.method.value if r.method else 'no method'}, "
    if r.plan_ms is not None:
        line += f"plan {r.plan_ms:.0f} ms, "
    line += f"call {r.latency_ms:.0f} ms"
    if r.flyable is not None:
        line += "; plan flyable" if r.flyable else "; plan NOT FLYABLE"
    refinement = r.refinement
    if refinement is not None:
        line += (f"; section refined {refinement.before_s:.0f} s -> "
                 f"{refinement.after_s:.0f} s" if refinement.status.is_refined
                 else f"; section not refined ({refinement.status.value}):"
                 f" {refinement.reason}")
    return line
