"""``rksp plan`` and ``rksp simulate`` in process, the error paths and exit codes, through
Typer's test runner (and the console entry point once, as a subprocess)."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from rich.console import Console
from typer.testing import CliRunner

from rksp.planner.core.scenario import builtin_scenario
from rksp.service import cli_plan
from rksp.service.cli import app, main, parse_command
from rksp.service.cli_progress import PlanProgress, stderr_console

ROOT = Path(__file__).resolve().parents[2]
PNG = b"\x89PNG\r\n\x1a\n"
runner = CliRunner()

#: a straight run with a hidden rock on its line: the sonar finds it at t = 14 s, LRK
#: repairs the plan once (``tests/service/test_simulate_server.py``)
HIDDEN_ROCK: dict[str, Any] = {
    "name": "hidden-rock", "bounds": {"min": [0, 0, 0], "max": [400, 400, 50]},
    "start": {"position": [30, 200, 15], "yaw": 0.0, "speed": 1.54},
    "goal": {"position": [370, 200, 15], "radius": 10.0}, "obstacles": [],
    "unknown_obstacles": [{"id": "rock", "type": "sphere", "center": [150, 200, 15],
                           "radius": 20}],
    "sensor": {"range": 80.0, "fov": 2.0944}, "clearance": 2.0}


def write(path: Path, payload: Any) -> Path:
    path.write_text(json.dumps(payload), encoding="utf-8")
    return path


def test_plan_writes_the_plan_file_and_plot_and_exits_zero(tmp_path: Path) -> None:
    out, plot = tmp_path / "plan.json", tmp_path / "plan.png"
    result = runner.invoke(app, ["plan", "open-water", "--seed", "1", "--no-refine",
                                 "-o", str(out), "--plot", str(plot)])
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith("EXACT: goal reached;")
    assert "flyable: every sample within the limits" in result.stdout
    assert result.stderr == "", "no progress display when stderr is not a terminal"
    payload = json.loads(out.read_text())
    assert {"status", "refinement", "message", "trajectory", "waypoints", "stats",
            "scenario", "plot"} <= set(payload)
    assert payload["scenario"] == builtin_scenario("open-water")
    assert payload["status"] == "EXACT" and len(payload["trajectory"]) > 100
    assert payload["refinement"] == "NOT_REQUESTED"
    assert payload["stats"]["rkp"]["seed"] == 1 and payload["stats"]["pruning"] is None
    assert payload["plot"]["kind"] == "plan" and payload["plot"]["tree"]
    assert plot.read_bytes()[:8] == PNG


def test_an_invalid_scenario_exits_2_naming_the_field(tmp_path: Path) -> None:
    raw = builtin_scenario("open-water")
    raw["goal"]["position"] = [370, 370, 80]
    out = tmp_path / "out.json"
    result = runner.invoke(app, ["plan", str(write(tmp_path / "bad.json", raw)),
                                 "-o", str(out)])
    assert result.exit_code == 2
    assert result.stderr.startswith("rksp: INVALID_GOAL: goal.position:")
    assert result.stderr.count("\n") == 1, "one line"
    written = json.loads(out.read_text())
    assert written["status"] == "INVALID_GOAL" and written["stats"]["field"] == "goal.position"
    assert written["scenario"] == raw


def test_a_goal_not_reached_exits_1() -> None:
    result = runner.invoke(app, ["plan", "maze-like", "--max-iterations", "3"])
    assert result.exit_code == 1
    assert result.stdout.startswith("APPROXIMATE")


def test_a_missing_file_and_bad_json_exit_2(tmp_path: Path) -> None:
    missing = runner.invoke(app, ["plan", str(tmp_path / "none.json")])
    assert missing.exit_code == 2
    assert "none.json: no such file, nor a built-in scenario (dynamic" in missing.stderr
    broken = tmp_path / "broken.json"
    broken.write_text("{not json", encoding="utf-8")
    result = runner.invoke(app, ["plan", str(broken)])
    assert result.exit_code == 2 and "broken.json: not valid JSON" in result.stderr


@pytest.mark.parametrize(("option", "value"), [
    ("--time-budget", "0"), ("--time-budget", "-1"), ("--time-budget", "nan"),
    ("--time-budget", "inf"), ("--refine-budget", "nan"), ("--refine-budget", "0")])
def test_a_budget_must_be_a_positive_finite_number(option: str, value: str) -> None:
    result = runner.invoke(app, ["plan", "open-water", option, value])
    assert result.exit_code == 2
    assert result.stderr.startswith(f"rksp: Invalid value for '{option}': must be a positive"
                                    " number of seconds, got")


@pytest.mark.parametrize(("args", "message"), [
    (["plan", "open-water", "--objective", "fastest"],
     "Invalid value for '--objective': Value error, 'fastest' is not one of 'cruise',"
     " 'min_time', 'min_energy'. (try 'rksp plan --help')"),
    (["plan", "open-water", "--seed", "-1"], "Invalid value for '--seed': Input should be"
                                             " greater than or equal to 0 (try 'rksp plan"
                                             " --help')"),
    (["plan"], "Missing argument 'scenario'. (try 'rksp plan --help')"),
    (["fly"], "No such command 'fly'. (try 'rksp --help')"),
    (["simulate", "unknown-static", "--replan-budget", "nan"],
     "Invalid value for '--replan-budget': must be a positive number of seconds, got nan"
     " (try 'rksp simulate --help')")])
def test_a_usage_error_is_one_line_and_exits_2(args: list[str], message: str) -> None:
    result = runner.invoke(app, args)
    assert result.exit_code == 2
    assert result.stderr == f"rksp: {message}\n"


def test_in_process_options_are_refused_with_a_server() -> None:
    for args in (["plan", "open-water", "--max-iterations", "10"],
                 ["plan", "open-water", "--refine-budget", "5"],
                 ["simulate", "open-water", "--replan-budget", "5"]):
        result = runner.invoke(app, [*args, "--server", "http://127.0.0.1:9"])
        assert result.exit_code == 2, args
        assert "in-process option" in result.stderr, result.stderr


def test_an_unexpected_error_exits_70_with_one_line_and_a_hint(
        monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(*args: Any, **kwargs: Any) -> None:
        raise RuntimeError("the planner broke")

    monkeypatch.setattr(cli_plan, "plan", broken)
    monkeypatch.delenv("RKSP_DEBUG", raising=False)
    result = runner.invoke(app, ["plan", "open-water"])
    assert result.exit_code == 70, "never 1, the code of a goal not reached"
    assert result.stderr.splitlines() == [
        "rksp: unexpected error: RuntimeError: the planner broke",
        "rksp: this is a bug; run again with RKSP_DEBUG=1 for the traceback and report it"]
    monkeypatch.setenv("RKSP_DEBUG", "1")
    debug = runner.invoke(app, ["plan", "open-water"])
    assert debug.exit_code == 70
    assert "Traceback (most recent call last)" in debug.stderr
    assert "in broken" in debug.stderr


def test_main_returns_the_exit_code_rather_than_exiting(tmp_path: Path) -> None:
    assert main(["plan", str(tmp_path / "none.json")]) == 2
    assert main(["fly"]) == 2
    assert main(["validate", "open-water"]) == 0
    assert main(["--help"]) == 0


def test_parse_command_gives_a_command_and_its_parameters() -> None:
    command, params = parse_command(["serve", "--host", "0.0.0.0", "--port", "8000"])
    assert (command, params["host"], params["port"]) == ("serve", "0.0.0.0", 8000)
    assert parse_command(["worker", "--burst"]) == ("worker", {"burst": True, "name": None})


def test_the_console_entry_point_runs_a_command() -> None:
    result = subprocess.run([sys.executable, "-m", "rksp.service.cli", "validate",
                             "narrow-passage"], cwd=ROOT, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("narrow-passage: valid: 'narrow-passage'")


def test_a_mission_on_a_refused_scenario_exits_2(tmp_path: Path) -> None:
    missing = runner.invoke(app, ["simulate", str(tmp_path / "nope.json")])
    assert missing.exit_code == 2 and "nope.json: no such file" in missing.stderr
    raw = dict(HIDDEN_ROCK, start={"position": [30, 200, 15], "pitch": 1.0})
    refused = runner.invoke(app, ["simulate", str(write(tmp_path / "bad.json", raw))])
    assert refused.exit_code == 2
    assert refused.stderr.startswith("rksp: INVALID_START: start.pitch:")


@pytest.mark.parametrize("command", ["demo", "plan", "simulate", "replan", "serve", "worker",
                                     "plot", "export", "validate"])
def test_every_command_has_help_with_an_example(command: str) -> None:
    result = runner.invoke(app, [command, "--help"])
    assert result.exit_code == 0
    assert "Example: " in result.stdout and f"rksp {command}" in result.stdout


def test_the_progress_shows_the_tree_then_the_refinement() -> None:
    screen = io.StringIO()
    console = Console(file=screen, force_terminal=True, width=120)
    with PlanProgress(console, 30.0, refine=True) as display:
        display.tree(120, 80, 412.5, 1.5)
        display.event({"event": "progress", "iterations": 300, "vertices": 200,
                       "best_distance_m": 35.25, "elapsed_s": 3.0, "budget_s": 30.0})
        display.event({"event": "first_path", "version": 1, "duration_s": 351.0,
                       "length_m": 548.0})
        display.event({"event": "refined", "version": 2, "refinement": "REFINED"})
    shown = screen.getvalue()
    assert "RKP: 80 vertices, 412.5 m to the goal" in shown
    assert "RKP: 200 vertices, 35.2 m to the goal" in shown
    assert "first path: 548 m, 351 s" in shown
    assert "NPO: pruning, refining" in shown
    assert "refined: version 2, REFINED" in shown
    assert "/ 30 s" in shown, "the elapsed time of the budget"


def test_the_progress_is_off_when_quiet_or_not_on_a_terminal(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert stderr_console(quiet=True) is None
    assert stderr_console(quiet=False) is None, "a pipe or a file is no terminal"
    quiet = PlanProgress(None, 30.0, refine=True)
    with quiet:
        quiet.tree(1, 1, 1.0, 0.1)
    assert not quiet.active
