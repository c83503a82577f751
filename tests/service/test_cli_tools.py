"""``rksp validate``, ``export``, ``plot``, ``serve`` and ``worker`` through Typer's test
runner: the happy paths and the main error paths (exit codes and messages)."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rksp.planner.core.scenario import builtin_scenario
from rksp.service.cli import app
from rksp.service.launch import free_port

PNG = b"\x89PNG\r\n\x1a\n"
runner = CliRunner()


def write(path: Path, payload: Any) -> Path:
    path.write_text(json.dumps(payload), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A plan file of ``rksp plan open-water --no-refine`` (seed 0)."""
    out = tmp_path_factory.mktemp("plan") / "plan.json"
    result = runner.invoke(app, ["plan", "open-water", "--no-refine", "-o", str(out)])
    assert result.exit_code == 0, result.output
    return out


def test_validate_a_valid_scenario_exits_0_with_a_summary() -> None:
    result = runner.invoke(app, ["validate", "maze-like"])
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith("maze-like: valid: 'maze-like', ")
    assert "known obstacles" in result.stdout and "start to goal" in result.stdout


def test_validate_names_every_structural_problem(tmp_path: Path) -> None:
    raw = builtin_scenario("open-water")
    raw["obstacles"][0]["radius"] = -5
    raw["obstacles"].append(copy.deepcopy(raw["obstacles"][1]))
    raw["obstacles"].append({"type": "blob", "center": [0, 0, 0]})
    raw["goal"]["radius"] = True
    raw["bounds"]["max"][2] = -1
    raw["start"]["position"] = [1, 2]
    raw["comment"] = "an unknown key"
    result = runner.invoke(app, ["validate", str(write(tmp_path / "bad.json", raw))])
    assert result.exit_code == 2
    lines = result.stderr.splitlines()
    where = [line.split(": ")[2] for line in lines if "warning" not in line][:-1]
    assert sorted(where) == sorted([
        "start.position", "goal.radius", "obstacles[0].radius", "obstacles[4]",
        "bounds.max[2]", "obstacles[3].id"])
    assert f"rksp: {tmp_path / 'bad.json'}: obstacles[3].id: duplicate id 'b1'" in lines
    assert any("obstacles[0].radius: Input should be greater than 0, got -5" in line
               for line in lines)
    assert any("warning: comment: unknown field" in line for line in lines)
    assert lines[-1].endswith(": 6 problems")


def test_validate_names_the_start_and_the_goal_problems_both(tmp_path: Path) -> None:
    raw = builtin_scenario("open-water")
    raw["start"]["position"] = raw["obstacles"][0]["center"]
    raw["goal"]["position"] = [5000, 0, 10]
    result = runner.invoke(app, ["validate", str(write(tmp_path / "s.json", raw))])
    assert result.exit_code == 2
    assert result.stderr.splitlines()[:2] == [
        f"rksp: {tmp_path / 's.json'}: start.position: inside obstacle 's1'",
        f"rksp: {tmp_path / 's.json'}: goal.position: [5000.0, 0.0, 10.0] is outside bounds"]


def test_validate_names_a_goal_the_current_keeps_out_of_reach(tmp_path: Path) -> None:
    raw = builtin_scenario("river-crossing")
    raw["current"] = {"type": "uniform", "velocity": [0.0, 5.0, 0.0]}
    result = runner.invoke(app, ["validate", str(write(tmp_path / "c.json", raw))])
    assert result.exit_code == 2
    assert result.stderr.splitlines()[0].startswith(
        f"rksp: {tmp_path / 'c.json'}: current: the goal is unreachable:")


def test_validate_refuses_what_is_no_scenario(tmp_path: Path) -> None:
    listed = runner.invoke(app, ["validate", str(write(tmp_path / "list.json", [1, 2]))])
    assert listed.exit_code == 2
    assert "scenario: must be a JSON object, got list" in listed.stderr
    missing = runner.invoke(app, ["validate", str(tmp_path / "none.json")])
    assert missing.exit_code == 2 and "no such file" in missing.stderr


@pytest.mark.parametrize(("fmt", "marker"), [
    ("moos", "BHV_Waypoint"), ("ros-json", '"poses"'), ("ros-yaml", "poses:"),
    ("csv", "t_s"), ("geojson", '"LineString"')])
def test_export_writes_each_format(plan_file: Path, tmp_path: Path, fmt: str,
                                   marker: str) -> None:
    stdout = runner.invoke(app, ["export", str(plan_file), "--format", fmt,
                                 "--origin", "43.1,5.9"])
    assert stdout.exit_code == 0, stdout.output
    assert marker in stdout.stdout
    out = tmp_path / f"plan.{fmt}"
    written = runner.invoke(app, ["export", str(plan_file), "--format", fmt, "--origin",
                                  "43.1,5.9", "-o", str(out)])
    assert written.exit_code == 0
    assert out.read_text(encoding="utf-8") == stdout.stdout


def test_export_errors_exit_2_naming_the_field(plan_file: Path, tmp_path: Path) -> None:
    no_origin = runner.invoke(app, ["export", str(plan_file), "--format", "geojson"])
    assert no_origin.exit_code == 2 and f"{plan_file}: origin:" in no_origin.stderr
    bad_format = runner.invoke(app, ["export", str(plan_file), "--format", "kml"])
    assert bad_format.exit_code == 2 and "format: must be one of moos" in bad_format.stderr
    bad_origin = runner.invoke(app, ["export", str(plan_file), "--format", "geojson",
                                     "--origin", "north"])
    assert bad_origin.exit_code == 2
    assert "Invalid value for '--origin': must be LAT,LON" in bad_origin.stderr
    empty = write(tmp_path / "empty.json", {"status": "TIMEOUT", "trajectory": []})
    no_path = runner.invoke(app, ["export", str(empty), "--format", "csv"])
    assert no_path.exit_code == 2 and "trajectory" in no_path.stderr


def test_plot_takes_the_scenario_of_a_file_without_one(plan_file: Path,
                                                       tmp_path: Path) -> None:
    bare = json.loads(plan_file.read_text(encoding="utf-8"))
    del bare["scenario"]
    source = write(tmp_path / "bare.json", bare)
    refused = runner.invoke(app, ["plot", str(source), "-o", str(tmp_path / "a.png")])
    assert refused.exit_code == 2 and "scenario" in refused.stderr
    out = tmp_path / "b.png"
    drawn = runner.invoke(app, ["plot", str(source), "-o", str(out), "--scenario",
                                "open-water"])
    assert drawn.exit_code == 0, drawn.output
    assert drawn.stdout == f"plot written to {out}\n"
    assert out.read_bytes()[:8] == PNG and out.stat().st_size > 20_000


def test_plot_errors_exit_2(tmp_path: Path) -> None:
    missing = runner.invoke(app, ["plot", str(tmp_path / "none.json"), "-o", "x.png"])
    assert missing.exit_code == 2 and "none.json: no such file" in missing.stderr
    broken = tmp_path / "broken.json"
    broken.write_text("{", encoding="utf-8")
    bad = runner.invoke(app, ["plot", str(broken), "-o", str(tmp_path / "x.png")])
    assert bad.exit_code == 2 and "not valid JSON" in bad.stderr


@pytest.mark.parametrize("command", ["serve", "worker"])
def test_serve_and_worker_refuse_bad_settings_naming_the_variable(
        command: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("RKSP_WORKERS", "many")
    result = runner.invoke(app, [command])
    assert result.exit_code == 2
    assert result.stderr == "rksp: RKSP_WORKERS: must be an integer, got 'many'\n"


def test_worker_runs_the_scale_out_worker_and_passes_its_exit_code(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("RKSP_REDIS_URL", raising=False)
    unset = runner.invoke(app, ["worker", "--burst"])
    assert unset.exit_code == 2 and "RKSP_REDIS_URL" in unset.stderr
    monkeypatch.setenv("RKSP_REDIS_URL", f"redis://127.0.0.1:{free_port()}/0")
    down = runner.invoke(app, ["worker", "--burst", "--name", "cli-test"])
    assert down.exit_code == 3 and "cannot reach Redis" in down.stderr
