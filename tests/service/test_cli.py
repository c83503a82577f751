"""``rksp plan`` through the real console entry point."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from rksp.planner.core.scenario import builtin_scenario

ROOT = Path(__file__).resolve().parents[2]


def rksp(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "rksp.service.cli", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


def test_plan_writes_json_and_plot_and_exits_zero(tmp_path: Path) -> None:
    out, plot = tmp_path / "plan.json", tmp_path / "plan.png"
    result = rksp("plan", "open-water", "--seed", "1", "--no-refine",
                  "-o", str(out), "--plot", str(plot))
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("EXACT")
    payload = json.loads(out.read_text())
    assert set(payload) == {"status", "refinement", "message", "trajectory", "waypoints",
                            "stats"}
    assert payload["status"] == "EXACT" and len(payload["trajectory"]) > 100
    assert payload["refinement"] == "NOT_REQUESTED"
    assert payload["stats"]["rkp"]["seed"] == 1
    assert payload["stats"]["refinement"]["status"] == "NOT_REQUESTED"
    assert payload["stats"]["pruning"] is None
    assert plot.read_bytes()[:4] == b"\x89PNG"


def test_invalid_scenario_exits_2_naming_the_field(tmp_path: Path) -> None:
    raw = builtin_scenario("open-water")
    raw["goal"]["position"] = [370, 370, 80]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(raw))
    out = tmp_path / "out.json"
    result = rksp("plan", str(bad), "-o", str(out))
    assert result.returncode == 2
    assert "INVALID_GOAL: goal.position" in result.stderr
    assert json.loads(out.read_text())["status"] == "INVALID_GOAL"


def test_unreached_goal_exits_1() -> None:
    result = rksp("plan", "maze-like", "--max-iterations", "3")
    assert result.returncode == 1
    assert result.stdout.startswith("APPROXIMATE")


def test_missing_file_and_bad_json_exit_2(tmp_path: Path) -> None:
    assert "no such file" in rksp("plan", str(tmp_path / "none.json")).stderr
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    result = rksp("plan", str(broken))
    assert result.returncode == 2 and "not valid JSON" in result.stderr


@pytest.mark.parametrize(("option", "value"), [
    ("--time-budget", "0"), ("--time-budget", "-1"), ("--time-budget", "nan"),
    ("--time-budget", "inf"), ("--refine-budget", "nan"), ("--refine-budget", "0")])
def test_a_budget_must_be_a_positive_finite_number(option: str, value: str) -> None:
    result = rksp("plan", "open-water", option, value)
    assert result.returncode == 2
    assert f"{option} must be a positive number of seconds, got" in result.stderr


def test_replan_budget_must_be_a_positive_finite_number() -> None:
    result = rksp("simulate", "unknown-static", "--replan-budget", "nan")
    assert result.returncode == 2
    assert "--replan-budget must be a positive number of seconds" in result.stderr


def test_simulate_writes_run_json_and_plot(tmp_path: Path) -> None:
    out, plot = tmp_path / "run.json", tmp_path / "run.png"
    result = rksp("simulate", "unknown-static", "-o", str(out),
                  "--plot", str(plot))
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("REACHED")
    run = json.loads(out.read_text())
    assert set(run) == {"status", "executed", "replans", "stats"}
    assert run["status"] == "REACHED"
    assert {"t", "trigger", "method", "status", "latency_ms"} <= set(run["replans"][0])
    stats = run["stats"]
    assert stats["replanned_local_paths"] >= 1
    assert stats["offspring_vertices"] > 0 and stats["path_cost_m"] > 1000
    assert plot.read_bytes()[:4] == b"\x89PNG"
