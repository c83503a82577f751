"""The ``rksp`` command line (Typer): plan, fly, re-plan, serve, plot, export, validate.

=========================  ===========================================================
``rksp demo``              the dynamics demo, then a plan (RKP + NPO) of
                           ``narrow-passage`` with its plot
``rksp plan SCENARIO``     plan a scenario, in process or ``--server URL``
``rksp simulate SCENARIO`` fly a mission (sense, re-plan), in process or ``--server URL``
``rksp replan PLAN_ID``    re-plan a plan of a server around obstacle changes
``rksp serve``             the REST service
``rksp worker``            a planning worker of the Redis scale-out
``rksp plot FILE``         the figure of a plan or run file
``rksp export FILE``       a plan as MOOS-IvP, ROS 2, GeoJSON or CSV
``rksp validate SCENARIO`` every problem of a scenario, one per line
=========================  ===========================================================

Every command has ``--help`` with an example.  Exit codes: 0 success; 1 the planning
outcome was not reached (plan not ``EXACT``, goal not reached, no safe re-plan); 2 bad
input (a missing file, bad JSON, an invalid scenario or option); 3 a server or
connection error; 70 an unexpected error (a bug: one line and a hint; ``RKSP_DEBUG=1``
prints the traceback); 130 interrupted.  Errors are one line on stderr
(:mod:`rksp.service.cli_common`).  Progress (a plan's tree and refinement, a
mission's re-plans) is drawn on stderr when it is a terminal, unless ``--quiet``.

:func:`main` is the console script: it returns the exit code (tests call it with
``argv``); the commands live in ``cli_plan``, ``cli_mission``, ``cli_tools`` and
``cli_validate``, each a thin wrapper over a library, service or client call.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any

import typer
from typer.core import TyperGroup

from rksp.service.cli_common import (
    DEMO_SCENARIO,
    EXIT_BAD_INPUT,
    EXIT_CODES_HELP,
    EXIT_OK,
    ApiKey,
    ArriveBy,
    Objective,
    OneLineErrors,
    Plot,
    Quiet,
    Scenario,
    Seed,
    Server,
    Speed,
    TimeBudget,
    file_option,
    guarded,
    output_option,
    positive_seconds,
)
from rksp.service.cli_tools import checked_origin

app = typer.Typer(name="rksp", cls=OneLineErrors, help="rksp: kinodynamic trajectory"
                  " planning for AUVs (RKP + NPO + LRK), in process or through the rksp"
                  " service.", epilog=EXIT_CODES_HELP, add_completion=False,
                  pretty_exceptions_enable=False, rich_markup_mode="markdown")

@app.command("demo", epilog="Example: rksp demo")
@guarded
def demo(plot: Annotated[Path, typer.Option("--plot", metavar="PNG",
                                            help="PNG of the dynamics demo")]
         = Path("rksp-demo.png"),
         scenario: Annotated[str, typer.Option(
             "--scenario", help="scenario planned after the dynamics demo (file or"
                                " built-in name)")] = DEMO_SCENARIO,
         quiet: Quiet = False) -> int:
    """The dynamics demo, then a plan of a built-in scenario (RKP + NPO).

    The demo flies turning circles and a depth step on the built-in vehicle (figures
    printed, a PNG written), then plans the scenario (seed 0) and writes
    rksp-demo-plan.json and rksp-demo-plan.png.
    """
    from rksp.service.cli_plan import run_demo_command

    return run_demo_command(plot, scenario, quiet)


@app.command("plan", epilog="Example: rksp plan maze-like --seed 0 -o plan.json --plot"
             " plan.png   (through a server: --server http://127.0.0.1:8000)")
@guarded
def plan(scenario: Scenario, server: Server = None, api_key: ApiKey = None, seed: Seed = 0,
         time_budget: TimeBudget = 30.0,
         max_iterations: Annotated[int | None, typer.Option(
             "--max-iterations", min=1,
             help="RKP's iteration cap (default 50000; in process only)")] = None,
         no_refine: Annotated[bool, typer.Option(
             "--no-refine", help="skip NPO (pruning and the multiple-shooting refinement):"
                                 " the raw RKP path")] = False,
         refine_budget: Annotated[float | None, typer.Option(
             "--refine-budget", metavar="S", callback=positive_seconds,
             help="cap on IPOPT's wall time, s (in process only)")] = None,
         objective: Objective = None, speed: Speed = None, arrive_by: ArriveBy = None,
         output: Annotated[Path | None, output_option("the plan file")] = None,
         plot_png: Plot = None, quiet: Quiet = False) -> int:
    """Plan a trajectory: RKP, then NPO's pruning and refinement.

    In this process, or through the service with --server. Exit 0 on EXACT, 1 when the
    goal was not reached, 2 when the scenario is refused (the field named).
    """
    from rksp.service.cli_plan import PlanArgs, run_plan

    args = PlanArgs(scenario, seed, time_budget, max_iterations, not no_refine, refine_budget,
                    objective, speed, arrive_by, output, plot_png, quiet)
    return run_plan(args, server, api_key)


@app.command("simulate", epilog="Example: rksp simulate unknown-static -o run.json --plot"
             " run.png   (through a server: --server http://127.0.0.1:8000)")
@guarded
def simulate(scenario: Scenario, server: Server = None, api_key: ApiKey = None,
             seed: Seed = 0, time_budget: TimeBudget = 30.0,
             replan_budget: Annotated[float | None, typer.Option(
                 "--replan-budget", metavar="S", callback=positive_seconds,
                 help="wall-time budget of one re-plan, s (default 2; in process only: a"
                      " server's is its RKSP_REPLAN_BUDGET_S)")] = None,
             no_refine: Annotated[bool, typer.Option(
                 "--no-refine", help="no NPO: fly the unrefined RKP plan, re-planned"
                                     " sections unrefined too (as the service does)")] = False,
             objective: Objective = None, speed: Speed = None, arrive_by: ArriveBy = None,
             output: Annotated[Path | None, output_option("the run file")] = None,
             plot_png: Plot = None, quiet: Quiet = False) -> int:
    """Fly a mission: plan, fly, sense hidden and moving obstacles, re-plan (LRK).

    The vehicle and its sonar are simulated here; the planning is done in this process,
    or by the service with --server. Exit 0 when the goal is reached, 1 when not.
    """
    from rksp.service.cli_mission import MissionArgs, run_simulate

    args = MissionArgs(scenario, seed, time_budget, replan_budget, not no_refine, objective,
                       speed, arrive_by, output, plot_png, quiet)
    return run_simulate(args, server, api_key)


@app.command("replan", epilog="Example: rksp replan 3f2a9c --server http://127.0.0.1:8000"
             " --version 2 --t 120 --add rocks.json -o replan.json")
@guarded
def replan(plan_id: Annotated[str, typer.Argument(metavar="PLAN_ID", help="the plan's id",
                                                  show_default=False)],
           server: Annotated[str, typer.Option("--server", metavar="URL",
                                               help="the rksp service")],
           version: Annotated[int, typer.Option(
               "--version", min=1, help="the version flown (the plan's latest)")],
           t: Annotated[float, typer.Option("--t", metavar="S",
                                            help="mission time of the re-plan, s")],
           api_key: ApiKey = None,
           add: Annotated[Path | None, file_option("new static obstacles: a JSON list of"
                                             " obstacles (scenario format)")] = None,
           update: Annotated[Path | None, file_option("changed static obstacles (known ids), a"
                                                " JSON list")] = None,
           remove: Annotated[list[str] | None, typer.Option(
               "--remove", metavar="ID", help="an obstacle id to remove (repeat the option"
                                              " for more)")] = None,
           moving: Annotated[Path | None, file_option("moving-obstacle sightings (velocity,"
                                                " timestamp_s), a JSON list")] = None,
           state: Annotated[Path | None, file_option("the vehicle's measured state")] = None,
           output: Annotated[Path | None, output_option("the answer")] = None) -> int:
    """Re-plan a plan of a server around obstacle changes (POST /replan).

    STILL_VALID or REPLANNED exit 0, NO_SAFE_REPLAN exit 1.
    """
    from rksp.service.cli_tools import run_replan

    files = {"add": add, "update": update, "moving": moving}
    return run_replan(plan_id, server, api_key, version, t, files, remove or [], state,
                      output)


@app.command("serve", epilog="Example: RKSP_DATA_DIR=./rksp-data rksp serve --port 8000")
@guarded
def serve(host: Annotated[str, typer.Option("--host", help="address to listen on")]
          = "127.0.0.1",
          port: Annotated[int, typer.Option("--port", min=1, max=65535, help="port")]
          = 8000) -> int:
    """Run the REST service (OpenAPI at /docs); settings from the RKSP_* variables."""
    from rksp.service.cli_tools import run_serve

    return run_serve(host, port)


@app.command("worker", epilog="Example: RKSP_REDIS_URL=redis://localhost:6379/0 rksp worker")
@guarded
def worker(burst: Annotated[bool, typer.Option(
               "--burst", help="stop when the queue is empty")] = False,
           name: Annotated[str | None, typer.Option("--name",
                                                    help="the worker's name")] = None) -> int:
    """Run a planning worker of the Redis scale-out (settings from the RKSP_* variables)."""
    from rksp.service.cli_tools import run_worker_command

    return run_worker_command(burst, name)


@app.command("plot", epilog="Example: rksp plot plan.json -o plan.png")
@guarded
def plot(source: Annotated[Path, typer.Argument(
             metavar="PLAN_OR_RUN", help="a plan or run file (rksp plan / simulate -o)",
             show_default=False)],
         output: Annotated[Path, typer.Option("-o", "--output", metavar="PNG",
                                              help="write the figure here")],
         scenario: Annotated[str | None, typer.Option(
             "--scenario", metavar="SCENARIO", help="the scenario (file or built-in name),"
                                                    " for a file without one")] = None) -> int:
    """Draw a plan (top view, depth profile, controls and rates) or a mission."""
    from rksp.service.cli_tools import run_plot

    return run_plot(source, output, scenario)


@app.command("export", epilog="Example: rksp export plan.json --format geojson --origin"
             " 43.1,5.9 -o plan.geojson")
@guarded
def export(plan_file: Annotated[Path, typer.Argument(metavar="PLAN", help="a plan file",
                                                     show_default=False)],
           fmt: Annotated[str, typer.Option(
               "--format", metavar="FORMAT",
               help="moos, ros-json, ros-yaml, geojson or csv")],
           origin: Annotated[str | None, typer.Option(
               "--origin", metavar="LAT,LON", callback=checked_origin,
               help="deg, the NED origin on the surface (geojson needs it)")] = None,
           frame_id: Annotated[str, typer.Option("--frame-id",
                                                 help="the ROS world frame")] = "map",
           output: Annotated[Path | None, output_option("the export (default stdout)")] = None
           ) -> int:
    """Export a plan for a vehicle: MOOS-IvP, ROS 2 nav_msgs/Path, GeoJSON or CSV."""
    from rksp.service.cli_tools import parse_origin, run_export

    return run_export(plan_file, fmt, parse_origin(origin), frame_id, output)


@app.command("validate", epilog="Example: rksp validate my-scenario.json")
@guarded
def validate(scenario: Scenario) -> int:
    """Check a scenario and name every problem, one per line.

    Each problem is its field's JSON path and the reason. Exit 0 and a summary when
    valid, 2 when not.
    """
    from rksp.service.cli_validate import run_validate

    return run_validate(scenario)


def parse_command(argv: Sequence[str]) -> tuple[str, dict[str, Any]]:
    """The sub-command ``argv`` names and its parameters, parsed but not run
    (``typer.TyperException``, Click's usage error, for a bad command line)."""
    group = typer.main.get_command(app)
    assert isinstance(group, TyperGroup)
    with group.make_context("rksp", list(argv[:1]), resilient_parsing=True) as parent:
        command = group.get_command(parent, argv[0]) if argv else None
        if command is None:
            raise typer.BadParameter(f"no such command: {' '.join(argv[:1]) or '(none)'}")
        with command.make_context(argv[0], list(argv[1:]), parent=parent) as ctx:
            return argv[0], dict(ctx.params)


def _code(code: object) -> int:
    """A ``SystemExit`` code as an exit status."""
    if code is None:
        return EXIT_OK
    return code if isinstance(code, int) else EXIT_BAD_INPUT


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rksp`` console script: the exit code."""
    try:
        app(args=None if argv is None else list(argv), prog_name="rksp")
    except SystemExit as done:
        return _code(done.code)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
