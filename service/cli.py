"""The ``rksp`` command line.

- ``rksp demo [--plot PATH] [--scenario PATH]``: the dynamics demo on the
  built-in vehicle, then a plan (RKP + NPO) of the built-in ``open-water``
  scenario, written to ``rksp-demo-plan.json`` and ``rksp-demo-plan.png``.
- ``rksp plan SCENARIO.json [--seed N] [--time-budget S] [--no-refine]
  [--objective cruise|min_time|min_energy] [--speed M_S] [--arrive-by S]
  [-o plan.json] [--plot plan.png]``: plan with RKP and refine with NPO;
  exit 0 on EXACT, 1 when the goal was not reached, 2 on invalid input.
- ``rksp serve [--host H] [--port P]``: the REST service
  (:mod:`rksp.service.app`), settings from the ``RKSP_*`` variables.
- ``rksp simulate SCENARIO.json [--seed N] [--replan-budget S] [--no-refine]
  [--objective ...] [--speed M_S] [-o run.json] [--plot run.png]``: fly the
  mission with sensing and LRK re-planning; exit 0 when the goal is reached.

Each sub-command is a thin wrapper over a library call.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rksp.mission.flight import MissionStatus, ReplanRecord, fly_mission
from rksp.mission.interface import InProcessPlanner
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.flyability import FlyabilityReport
from rksp.planner.core.objective import ObjectiveKind, parse_objective
from rksp.planner.core.outcome import PlanStatus, Rejection, ReplanStatus
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_names, builtin_scenario
from rksp.planner.pipeline import PlanResult, PlanStats, plan
from rksp.planner.rkp.planner import RKPSettings
from rksp.service.demo import run_demo

EXIT_OK, EXIT_NOT_REACHED, EXIT_INVALID = 0, 1, 2


#: the built-in scenario ``rksp demo`` plans
DEMO_SCENARIO = "open-water"


def _demo(args: argparse.Namespace) -> int:
    figures = run_demo(args.plot)
    for line in figures.lines():
        print(line)
    if args.plot is not None:
        print(f"plot written to {args.plot}")
    if args.scenario is None:
        return EXIT_OK
    print(f"planning {args.scenario} (seed 0, RKP + NPO):")
    plan_args = argparse.Namespace(scenario=args.scenario, seed=0, time_budget=30.0,
                                   objective=None, speed=None, arrive_by=None,
                                   max_iterations=50_000, no_refine=False, refine_budget=None,
                                   output=Path("rksp-demo-plan.json"),
                                   plot=Path("rksp-demo-plan.png"))
    status = _plan(plan_args)
    print("plan written to rksp-demo-plan.json, plot to rksp-demo-plan.png")
    return status


def _read_scenario(source: str) -> Any:
    """The decoded scenario of a file path, or of a built-in scenario's name."""
    path = Path(source)
    if not path.exists() and source in builtin_names():
        return builtin_scenario(source)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SystemExit(_fail(f"{source}: no such file, nor a built-in scenario"
                               f" ({', '.join(builtin_names())})")) from None
    except (json.JSONDecodeError, ValueError) as err:
        # ValueError: e.g. an integer of more digits than Python converts
        raise SystemExit(_fail(f"{source}: not valid JSON ({err})")) from None


def _fail(message: str) -> int:
    print(f"rksp: {message}", file=sys.stderr)
    return EXIT_INVALID


def _write(payload: dict[str, Any], output: Path | None) -> None:
    if output is not None:
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text(json.dumps(payload), encoding="utf-8")


def _problem(args: argparse.Namespace) -> PlanningProblem | Rejection:
    """The scenario of ``args`` with its objective options, validated."""
    objective = parse_objective(args.objective, args.speed, args.arrive_by)
    if isinstance(objective, Rejection):
        return objective
    return build_problem(_read_scenario(args.scenario), objective)


def _plan(args: argparse.Namespace) -> int:
    problem = _problem(args)
    if not isinstance(problem, PlanningProblem):
        status = problem.status or PlanStatus.INVALID_PROBLEM
        _write({"status": status.value, "message": problem.message,
                "trajectory": [], "waypoints": [], "stats": {}}, args.output)
        return _fail(f"{status.value}: {problem.message}")
    deadline = Deadline.after(args.time_budget)
    settings = RKPSettings(seed=args.seed, max_iterations=args.max_iterations)
    result = plan(problem, settings, deadline, refine=not args.no_refine,
                  refine_budget=args.refine_budget)
    _write(result.to_json(), args.output)
    if args.plot is not None:
        from rksp.service.plots import plot_plan

        plot_plan(args.plot, problem.scenario, result)
    for line in _plan_lines(result):
        print(line)
    return EXIT_OK if result.status.is_success else EXIT_NOT_REACHED


def _plan_lines(result: PlanResult) -> list[str]:
    """The summary of a plan: RKP's figures and the plan's, then the refinement's."""
    stats, rkp = result.stats, result.stats.rkp
    lines = [f"{result.status.value}: {result.message}; {rkp.vertices} vertices,"
             f" {rkp.iterations} iterations, {rkp.planning_time_s:.2f} s"
             + (f", path {stats.path_length_m:.0f} m / {stats.duration_s:.0f} s"
                if stats.path_length_m is not None and stats.duration_s is not None else "")]
    refinement = stats.refinement
    if refinement.status.is_refined and stats.rkp_path and stats.pruned and stats.refined:
        lines.append(f"refined: {stats.rkp_path.duration_s:.0f} s (RKP) -> "
                     f"{stats.pruned.duration_s:.0f} s (pruned) -> "
                     f"{stats.refined.duration_s:.0f} s (refined), IPOPT"
                     f" {refinement.ipopt_return}")
    else:
        lines.append(f"not refined: {refinement.status.value}"
                     + (f" ({refinement.reason})" if refinement.reason else ""))
    if stats.energy_j is not None:
        lines.append(_energy_line(stats))
    if stats.flyability is not None:
        lines.append(_flyability_line(stats.flyability))
    return lines


def _energy_line(stats: PlanStats) -> str:
    """``cruise: energy 14540 J (5759 propulsive + 8782 hotel), mean speed 1.56 m/s ...``."""
    line = (f"{stats.objective.kind.value}: energy {stats.energy_j:.0f} J"
            f" ({stats.propulsive_energy_j:.0f} propulsive + {stats.hotel_energy_j:.0f} hotel),"
            f" mean speed {stats.mean_speed_mps:.3f} m/s over ground"
            f" ({stats.mean_water_speed_mps:.3f} through the water), ETA {stats.eta_s:.1f} s")
    if stats.arrives_by_deadline is not None:
        line += (f", {'meets' if stats.arrives_by_deadline else 'MISSES'} the deadline"
                 f" {stats.objective.arrive_by_s:g} s")
    return line


def _flyability_line(report: FlyabilityReport) -> str:
    """``flyable: every sample within the limits``, or what is not."""
    return ("flyable: every sample within the limits" if report.passed
            else f"NOT FLYABLE: {report.reason}")


def _simulate(args: argparse.Namespace) -> int:
    problem = _problem(args)
    if not isinstance(problem, PlanningProblem):
        return _fail(f"{problem.status}: {problem.message}")
    planner = InProcessPlanner(problem, replan_budget=args.replan_budget,
                               refine=not args.no_refine)
    mission = fly_mission(problem, planner, args.seed)
    _write(mission.to_json(), args.output)
    if args.plot is not None:
        from rksp.service.plots import plot_mission

        plot_mission(args.plot, problem.scenario, mission)
    print(f"{mission.status.value}: {len(mission.replans)} re-plan calls,"
          f" {mission.stats.replanned_local_paths} local paths re-planned,"
          f" {mission.stats.duration_s:.0f} s flown"
          + (f" ({mission.stats.reason})" if mission.stats.reason else ""))
    if mission.stats.flyability is not None:
        print(f"executed flight {_flyability_line(mission.stats.flyability)}")
    for r in mission.replans:
        if r.status is not ReplanStatus.STILL_VALID:
            print(f"  t={r.t:.0f} s {r.trigger}: {r.status.value} ({_replan_line(r)})")
    return EXIT_OK if mission.status is MissionStatus.REACHED else EXIT_NOT_REACHED


def _replan_line(r: ReplanRecord) -> str:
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


def _serve(args: argparse.Namespace) -> int:
    import uvicorn

    try:
        from rksp.service.app import create_app
    except ImportError as err:
        return _fail(f"rksp serve needs the rksp-client distribution (the wire types):"
                     f" pip install ./clients ({err})")
    from rksp.service.settings import Settings, SettingsError

    try:
        settings = Settings.from_env()
    except SettingsError as err:
        return _fail(str(err))
    uvicorn.run(create_app(settings), host=args.host, port=args.port, log_level="info")
    return EXIT_OK


def _scenario_arguments(command: argparse.ArgumentParser, output: str) -> None:
    """The scenario, seed, JSON output and plot arguments shared by plan and simulate."""
    command.add_argument("scenario", help="scenario JSON file (docs/scenario-format.md), or the"
                         f" name of a built-in one ({', '.join(builtin_names())})")
    command.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    command.add_argument("-o", "--output", type=Path, help=f"write the {output} JSON here")
    command.add_argument("--plot", type=Path, help="write a PNG plot here")
    command.add_argument("--objective", choices=[k.value for k in ObjectiveKind],
                         default=None, help="what the plan optimises (default cruise: the"
                         " shortest flyable path at --speed)")
    command.add_argument("--speed", type=float, default=None,
                         help="m/s through the water: the cruise speed (cruise), the cap"
                         " (min_time); default the vehicle's cruise speed (1.54)")
    command.add_argument("--arrive-by", type=float, default=None,
                         help="s, latest arrival of a min_energy plan")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``rksp``."""
    parser = argparse.ArgumentParser(prog="rksp", description="AUV trajectory planner")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="dynamics demo, then a plan of a built-in scenario")
    demo.add_argument("--plot", type=Path, default=Path("rksp-demo.png"),
                      help="PNG of the dynamics demo (default: rksp-demo.png)")
    demo.add_argument("--scenario", default=DEMO_SCENARIO,
                      help="scenario (file or built-in name) to plan after the dynamics demo"
                      " (default: open-water)")
    demo.set_defaults(handler=_demo)
    plan_cmd = sub.add_parser("plan", help="plan a trajectory for a scenario file")
    _scenario_arguments(plan_cmd, "plan")
    plan_cmd.add_argument("--time-budget", type=float, default=30.0,
                          help="planning wall-time budget in s (default 30)")
    plan_cmd.add_argument("--max-iterations", type=int, default=50_000,
                          help="iteration cap (default 50000)")
    plan_cmd.add_argument("--no-refine", action="store_true",
                          help="skip NPO (pruning and multiple-shooting refinement)")
    plan_cmd.add_argument("--refine-budget", type=float, default=None,
                          help="cap on IPOPT's wall time in s (default: what the time budget"
                          " leaves)")
    plan_cmd.set_defaults(handler=_plan)
    sim = sub.add_parser("simulate", help="fly a mission: plan, sense, re-plan")
    _scenario_arguments(sim, "run")
    sim.add_argument("--replan-budget", type=float, default=2.0,
                     help="wall-time budget of one re-plan in s (default 2)")
    sim.add_argument("--no-refine", action="store_true",
                     help="fly the unrefined RKP plan (cruise speed)")
    sim.set_defaults(handler=_simulate)
    serve = sub.add_parser("serve", help="run the REST service (settings from RKSP_* variables)")
    serve.add_argument("--host", default="127.0.0.1", help="address to listen on")
    serve.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    serve.set_defaults(handler=_serve)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rksp`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    for name in ("time_budget", "refine_budget", "replan_budget"):
        value = getattr(args, name, None)
        if value is not None and not (math.isfinite(value) and value > 0):
            parser.error(f"--{name.replace('_', '-')} must be a positive number of seconds,"
                         f" got {value}")
    if getattr(args, "max_iterations", 1) < 1:
        parser.error("--max-iterations must be >= 1")
    return int(args.handler(args))


if __name__ == "__main__":
    sys.exit(main())
