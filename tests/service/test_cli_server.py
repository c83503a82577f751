"""``rksp plan``, ``simulate`` and ``replan`` against a real server on loopback (an API
key asked for), through Typer's test runner: the happy paths, the server's errors
(exit 3; 2 for a refused input) and the progress drawn from the server-sent events."""

from __future__ import annotations

import io
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rich.console import Console
from typer.testing import CliRunner

from rksp.planner.core.scenario import builtin_scenario
from rksp.service import cli_plan
from rksp.service.cli import app
from rksp.service.launch import free_port
from tests.service.live import Server

KEY = "cli-test-key"
PNG = b"\x89PNG\r\n\x1a\n"
runner = CliRunner()


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    live = Server(tmp_path_factory.mktemp("cli-server"), {"RKSP_API_KEYS": KEY})
    live.start()
    yield live
    live.stop()


def served(server: Server, *args: str) -> Any:
    """``rksp ARGS --server URL --api-key KEY`` through the test runner."""
    return runner.invoke(app, [*args, "--server", server.url, "--api-key", KEY])


def write(path: Path, payload: Any) -> Path:
    path.write_text(json.dumps(payload), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def plan_doc(server: Server, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The plan file of open-water (seed 0, unrefined) planned through the server, and
    plotted."""
    folder = tmp_path_factory.mktemp("served")
    out, plot = folder / "plan.json", folder / "plan.png"
    result = served(server, "plan", "open-water", "--no-refine", "-o", str(out),
                    "--plot", str(plot))
    assert result.exit_code == 0, result.output
    assert plot.read_bytes()[:8] == PNG
    assert result.stdout.startswith("EXACT: goal reached;")
    assert "(plan " in result.stdout.splitlines()[0] and "version 1)" in result.stdout
    document: dict[str, Any] = json.loads(out.read_text(encoding="utf-8"))
    return document


def test_a_plan_through_the_server_is_the_in_process_plan(plan_doc: dict[str, Any],
                                                          tmp_path: Path) -> None:
    assert plan_doc["scenario"] == builtin_scenario("open-water")
    assert plan_doc["version"] == 1 and plan_doc["plan_id"]
    here = tmp_path / "here.json"
    assert runner.invoke(app, ["plan", "open-water", "--no-refine", "-o",
                               str(here)]).exit_code == 0
    local = json.loads(here.read_text(encoding="utf-8"))
    assert plan_doc["status"] == local["status"] == "EXACT"
    assert plan_doc["trajectory"] == local["trajectory"], "same seed, same samples"
    assert plan_doc["waypoints"] == local["waypoints"]


def test_the_progress_follows_the_server_sent_events(server: Server,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    screen = io.StringIO()
    monkeypatch.setattr(cli_plan, "stderr_console",
                        lambda quiet: Console(file=screen, force_terminal=True, width=120))
    # RKP reports its tree every 0.5 s; seed 0's tree was at times done before its first
    # report (one run in six failed here, before and after this session's changes);
    # seed 2's takes longer (the test: 5 s instead of 3)
    result = served(server, "plan", "narrow-passage", "--no-refine", "--seed", "2")
    assert result.exit_code == 0, result.output
    shown = screen.getvalue()
    assert "RKP:" in shown and "vertices" in shown and "m to the goal" in shown, shown[-500:]
    assert result.stdout.startswith("EXACT")


def rock_on(plan_doc: dict[str, Any], t: float, radius: float = 10.0) -> dict[str, Any]:
    """A sphere centred on the plan's position at ``t`` (s)."""
    sample = min(plan_doc["trajectory"], key=lambda s: abs(s["t"] - t))
    return {"id": "rock", "type": "sphere", "center": sample["position"], "radius": radius}


def test_replan_repairs_the_plan_then_a_stale_version_is_refused(
        server: Server, plan_doc: dict[str, Any], tmp_path: Path) -> None:
    rocks = write(tmp_path / "rocks.json", [rock_on(plan_doc, 200.0)])
    out = tmp_path / "replan.json"
    result = served(server, "replan", plan_doc["plan_id"], "--version", "1", "--t", "20",
                    "--add", str(rocks), "-o", str(out))
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith(f"REPLANNED: plan {plan_doc['plan_id']} version 2, ")
    answer = json.loads(out.read_text(encoding="utf-8"))
    assert answer["status"] == "REPLANNED" and answer["version"] == 2
    assert answer["section_from_t"] <= 20.0 and answer["section"]
    centre = np.array(rock_on(plan_doc, 200.0)["center"])
    gaps = [np.linalg.norm(np.array(s["position"]) - centre) for s in answer["section"]]
    assert min(gaps) > 10.0, "the new plan keeps off the rock"
    stale = served(server, "replan", plan_doc["plan_id"], "--version", "1", "--t", "20",
                   "--update", str(rocks))
    assert stale.exit_code == 3
    assert stale.stderr.startswith("rksp: server: 409 VERSION_CONFLICT: version 1 is stale")
    assert "(field version)" in stale.stderr


def test_replan_input_errors_exit_2(server: Server, plan_doc: dict[str, Any],
                                    tmp_path: Path) -> None:
    bad = write(tmp_path / "bad.json", [{"id": "r", "type": "sphere", "center": [1, 2, 3],
                                        "radius": -1}])
    refused = served(server, "replan", plan_doc["plan_id"], "--version", "9", "--t", "1",
                     "--add", str(bad))
    assert refused.exit_code == 2
    assert "422 INVALID_REQUEST" in refused.stderr and "(field add.0" in refused.stderr
    not_list = write(tmp_path / "one.json", {"id": "r"})
    local = served(server, "replan", plan_doc["plan_id"], "--version", "1", "--t", "1",
                   "--add", str(not_list))
    assert local.exit_code == 2
    assert "(--add): must be a JSON list of obstacle objects" in local.stderr


def test_server_errors_exit_3(server: Server, plan_doc: dict[str, Any]) -> None:
    missing = served(server, "replan", "no-such-plan", "--version", "1", "--t", "1")
    assert missing.exit_code == 3
    assert missing.stderr.startswith("rksp: server: 404 NOT_FOUND:")
    no_key = runner.invoke(app, ["plan", "open-water", "--server", server.url])
    assert no_key.exit_code == 3 and "401 UNAUTHORIZED" in no_key.stderr
    down = runner.invoke(app, ["plan", "open-water", "--server",
                               f"http://127.0.0.1:{free_port()}"])
    assert down.exit_code == 3 and down.stderr.startswith("rksp: server: ")
    assert down.stderr.count("\n") == 1
    bad_url = runner.invoke(app, ["plan", "open-water", "--server", "ftp://x"])
    assert bad_url.exit_code == 2 and "http:// or https://" in bad_url.stderr


def test_refused_scenarios_through_the_server_exit_2(server: Server, tmp_path: Path) -> None:
    raw = builtin_scenario("open-water")
    raw["goal"]["position"] = [370, 370, 80]
    outside = served(server, "plan", str(write(tmp_path / "g.json", raw)))
    assert outside.exit_code == 2
    assert outside.stderr.startswith("rksp: INVALID_GOAL: goal.position:")
    raw["goal"]["radius"] = -1
    malformed = served(server, "plan", str(write(tmp_path / "r.json", raw)))
    assert malformed.exit_code == 2
    assert "422 INVALID_REQUEST" in malformed.stderr and "goal.radius" in malformed.stderr


def test_simulate_through_the_server(server: Server, tmp_path: Path) -> None:
    out = tmp_path / "run.json"
    result = served(server, "simulate", "open-water", "--no-refine", "-o", str(out))
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith("REACHED: 0 re-plan calls")
    run = json.loads(out.read_text(encoding="utf-8"))
    assert run["status"] == "REACHED" and run["scenario"] == builtin_scenario("open-water")
