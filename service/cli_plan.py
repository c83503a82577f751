"""``rksp plan`` and ``rksp demo``: plan a scenario in this process or through a server.

In process, :func:`rksp.planner.pipeline.plan` (RKP, then NPO) under one deadline;
with ``--server URL``, the service's ``POST /plan`` through the SDK's
:class:`~rksp_client.PlannerClient`, waiting for the final version.  Either way the
plan file (``-o``) is the plan's JSON (the shared format: ``status``,
``refinement``, ``message``, ``trajectory``, ``waypoints``, ``stats``; through a
server also ``plan_id`` and ``version``) with the ``scenario`` it was planned for, so
that ``rksp plot`` and ``rksp export`` need nothing else; and the summary lines
are made from that JSON, so they read the same either way.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rksp.planner.core.deadline import Deadline
from rksp.planner.core.objective import ObjectiveKind, parse_objective
from rksp.planner.core.outcome import PlanStatus, RefineStatus, Rejection
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.pipeline import PlanResult, plan
from rksp.planner.rkp.planner import RKPProgress, RKPSettings
from rksp.service.cli_common import (
    EXIT_BAD_INPUT,
    EXIT_NOT_REACHED,
    EXIT_OK,
    CliError,
    planner_client,
    read_scenario,
    say_error,
    write_json,
)
from rksp.service.cli_progress import PlanProgress, stderr_console

#: the statuses of a request refused before planning (exit 2: bad input)
INVALID_STATUSES = frozenset({PlanStatus.INVALID_START.value, PlanStatus.INVALID_GOAL.value,
                              PlanStatus.INVALID_PROBLEM.value})


@dataclass(frozen=True)
class PlanArgs:
    """What ``rksp plan`` was asked: the scenario (file or built-in name), RKP's seed,
    the budget (s), the iteration cap, whether to refine and IPOPT's cap (s), the
    objective, speed (m/s) and arrival deadline (s), where to write the plan and its
    plot, and whether to keep the progress display off."""

    scenario: str
    seed: int = 0
    time_budget: float = 30.0
    max_iterations: int | None = None
    refine: bool = True
    refine_budget: float | None = None
    objective: ObjectiveKind | None = None
    speed: float | None = None
    arrive_by: float | None = None
    output: Path | None = None
    plot: Path | None = None
    quiet: bool = False


def problem_of(raw: Any, objective: ObjectiveKind | None, speed: float | None,
               arrive_by: float | None) -> PlanningProblem | Rejection:
    """The scenario ``raw`` with its objective options, validated."""
    chosen = parse_objective(None if objective is None else objective.value, speed, arrive_by)
    if isinstance(chosen, Rejection):
        return chosen
    return build_problem(raw, chosen)


def rejected_json(rejection: Rejection) -> dict[str, Any]:
    """The plan JSON of a request refused before planning (as the service's)."""
    status = rejection.status or PlanStatus.INVALID_PROBLEM
    return {"status": status.value, "refinement": RefineStatus.NO_PATH.value,
            "message": rejection.message, "trajectory": [], "waypoints": [],
            "stats": {"field": rejection.field}}


def plan_here(args: PlanArgs, raw: Any) -> tuple[dict[str, Any], PlanResult | None,
                                                  PlanningProblem | None]:
    """Plan in this process: the plan JSON, the result and the problem (None, None
    when the request was refused before planning)."""
    problem = problem_of(raw, args.objective, args.speed, args.arrive_by)
    if not isinstance(problem, PlanningProblem):
        return rejected_json(problem), None, None
    settings = RKPSettings(seed=args.seed, max_iterations=args.max_iterations or 50_000)
    with PlanProgress(stderr_console(args.quiet), args.time_budget, args.refine) as display:
        def grown(growth: RKPProgress) -> None:
            display.tree(growth.iterations, growth.vertices, growth.best_distance_m,
                         growth.elapsed_s)

        def first(result: PlanResult) -> None:
            display.first_path(result.stats.duration_s, result.stats.path_length_m)

        result = plan(problem, settings, Deadline.after(args.time_budget), refine=args.refine,
                      refine_budget=args.refine_budget, progress=grown, on_first_path=first)
    return result.to_json(), result, problem


def plan_remote(args: PlanArgs, raw: Any, server: str, api_key: str | None) -> dict[str, Any]:
    """Plan through the service at ``server``: the final version's JSON (with
    ``plan_id`` and ``version``); the progress from its server-sent events."""
    if args.max_iterations is not None or args.refine_budget is not None:
        raise CliError("--max-iterations and --refine-budget are in-process options: the"
                       " service's plan takes --time-budget only")
    if not isinstance(raw, dict):
        raise CliError("scenario: must be a JSON object")
    options: dict[str, Any] = {
        "seed": args.seed, "time_budget_s": args.time_budget, "refine": args.refine,
        "objective": (args.objective or ObjectiveKind.CRUISE).value, "speed": args.speed,
        "arrive_by_s": args.arrive_by}
    client = planner_client(server, api_key)
    from rksp_client import PlanAccepted

    with client, PlanProgress(stderr_console(args.quiet), args.time_budget,
                              args.refine) as display:
        try:
            answer = client.plan(raw, wait=not display.active, **options)
        except ValueError as err:   # a scenario the client cannot send (e.g. with options)
            raise CliError(f"scenario: {err}") from None
        if isinstance(answer, PlanAccepted):
            with client.events(answer.plan_id) as stream:
                for event in stream:
                    display.event(event)
            answer = client.wait(answer.plan_id, args.time_budget + 120.0)
        payload: dict[str, Any] = answer.model_dump(mode="json")
    return payload


def plan_file_json(raw: Any, payload: dict[str, Any], result: PlanResult | None
                   ) -> dict[str, Any]:
    """The plan file: the plan's JSON with the ``scenario`` it was planned for; in process
    also the plot extras (RKP's tree and path: :mod:`rksp.service.plot_document`)."""
    if result is not None and isinstance(raw, dict):
        from rksp.service.plot_document import plan_document

        return plan_document(raw, result)
    return {**payload, "scenario": raw}


def plot_document(document: dict[str, Any], output: Path, written: Path | None) -> None:
    """Plot a plan file's document (``written``: where it is on disk, if it is)."""
    from rksp.service.plots import plot_file

    if written is not None:
        plot_file(written, output)
        return
    with tempfile.TemporaryDirectory() as folder:
        source = Path(folder) / "plan.json"
        write_json(document, source)
        plot_file(source, output)


def run_plan(args: PlanArgs, server: str | None = None, api_key: str | None = None) -> int:
    """``rksp plan``: plan, write the plan file and the plot, print the summary; the exit
    code (0 EXACT, 1 not reached, 2 refused)."""
    raw = read_scenario(args.scenario)
    result = problem = None
    if server is None:
        payload, result, problem = plan_here(args, raw)
    else:
        payload = plan_remote(args, raw, server, api_key)
    document = plan_file_json(raw, payload, result)
    if args.output is not None:
        write_json(document, args.output)
    if payload["status"] in INVALID_STATUSES:
        say_error(f"{payload['status']}: {payload['message']}")
        return EXIT_BAD_INPUT
    if args.plot is not None and result is not None and problem is not None:
        from rksp.service.plots import plot_plan

        plot_plan(args.plot, problem.scenario, result)
    elif args.plot is not None:
        plot_document(document, args.plot, args.output)
    for line in plan_lines(payload):
        print(line)
    return EXIT_OK if payload["status"] == PlanStatus.EXACT.value else EXIT_NOT_REACHED


def plan_lines(payload: dict[str, Any]) -> list[str]:
    """The summary of a plan's JSON: RKP's figures and the plan's, then the
    refinement's, the energy and the flyability check."""
    stats, rkp = payload.get("stats") or {}, (payload.get("stats") or {}).get("rkp") or {}
    line = f"{payload['status']}: {payload['message']}"
    if rkp:
        line += (f"; {rkp['vertices']} vertices, {rkp['iterations']} iterations,"
                 f" {rkp['planning_time_s']:.2f} s")
    if stats.get("path_length_m") is not None and stats.get("duration_s") is not None:
        line += f", path {stats['path_length_m']:.0f} m / {stats['duration_s']:.0f} s"
    if "plan_id" in payload:
        line += f" (plan {payload['plan_id']} version {payload['version']})"
    lines = [line]
    refinement = stats.get("refinement") or {}
    durations = [(stats.get(k) or {}).get("duration_s") for k in ("rkp_path", "pruned",
                                                                   "refined")]
    if refinement.get("status") == RefineStatus.REFINED.value and None not in durations:
        lines.append(f"refined: {durations[0]:.0f} s (RKP) -> {durations[1]:.0f} s (pruned)"
                     f" -> {durations[2]:.0f} s (refined), IPOPT"
                     f" {refinement.get('ipopt_return')}")
    elif refinement:
        reason = refinement.get("reason")
        lines.append(f"not refined: {refinement.get('status')}"
                     + (f" ({reason})" if reason else ""))
    if stats.get("energy_j") is not None:
        lines.append(energy_line(stats))
    if stats.get("flyability") is not None:
        lines.append(flyability_line(stats["flyability"]))
    return lines


def energy_line(stats: dict[str, Any]) -> str:
    """``cruise: energy 14540 J (5759 propulsive + 8782 hotel), mean speed 1.56 m/s ...``."""
    objective = stats.get("objective") or {}
    line = (f"{objective.get('kind', 'cruise')}: energy {stats['energy_j']:.0f} J"
            f" ({stats['propulsive_energy_j']:.0f} propulsive + {stats['hotel_energy_j']:.0f}"
            f" hotel), mean speed {stats['mean_speed_mps']:.3f} m/s over ground"
            f" ({stats['mean_water_speed_mps']:.3f} through the water), ETA"
            f" {stats['eta_s']:.1f} s")
    if stats.get("arrives_by_deadline") is not None:
        line += (f", {'meets' if stats['arrives_by_deadline'] else 'MISSES'} the deadline"
                 f" {objective.get('arrive_by_s'):g} s")
    return line


def flyability_line(report: dict[str, Any]) -> str:
    """``flyable: every sample within the limits``, or what is not."""
    return ("flyable: every sample within the limits" if report.get("passed")
            else f"NOT FLYABLE: {report.get('reason')}")


#: s, the budget of the demo's plan (:data:`~rksp.service.cli_common.DEMO_SCENARIO`):
#: room for NPO on a loaded machine (the plan ends when IPOPT does)
DEMO_BUDGET_S = 120.0
DEMO_PLAN, DEMO_PLOT = Path("rksp-demo-plan.json"), Path("rksp-demo-plan.png")


def run_demo_command(plot: Path | None, scenario: str, quiet: bool) -> int:
    """``rksp demo``: the dynamics demo's figures and plot, then a plan of ``scenario``
    (seed 0, RKP + NPO) written to :data:`DEMO_PLAN` and :data:`DEMO_PLOT`."""
    from rksp.service.demo import run_demo

    figures = run_demo(plot)
    for line in figures.lines():
        print(line)
    if plot is not None:
        print(f"plot written to {plot}")
    print(f"planning {scenario} (seed 0, RKP + NPO, budget {DEMO_BUDGET_S:g} s):")
    args = PlanArgs(scenario=scenario, time_budget=DEMO_BUDGET_S, output=DEMO_PLAN,
                    plot=DEMO_PLOT, quiet=quiet)
    code = run_plan(args)
    print(f"plan written to {DEMO_PLAN}, plot to {DEMO_PLOT}")
    return code
