"""A mission flown through the service gives the in-process outcome, same seed.

The mission: a straight run with a hidden rock on its line (the sonar finds it at
t = 14 s and LRK repairs the plan once), planned without NPO (``--no-refine``: no
refinement of the plan nor, as the service does for such a plan, of the re-planned
section).  In process: the console script, ``rksp simulate ... --replan-budget 30 -o
run.json --plot run.png``, run as a child process while, in this one, the same
mission flies through a real server on loopback
(:class:`~rksp.service.remote.RemotePlanner`).  Both re-plan with a budget (30 s) far
beyond what the call needs (0.2 s), so that no stage is cut short by the clock and the
outcome is the planner's, not the machine's load.

What may differ, and why: the samples carry their times rounded to the microsecond
(the shared format), so the mission's steps differ by up to 5e-7 s, and the executed
states by about 1e-6 (m, rad, m/s) after 220 s; the call latencies are wall times.
"""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rksp.mission.flight import MissionResult, fly_mission
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.trajectory import Trajectory, json_value
from rksp.planner.lrk.update import ObstacleUpdate, ReplanMethod, ReplanResult
from rksp.service.remote import RemotePlanner, trajectory_of
from rksp_client import PlannerClient
from tests.service.live import Server
from tests.service.test_cli import HIDDEN_ROCK

ROOT = Path(__file__).resolve().parents[2]
PNG = b"\x89PNG\r\n\x1a\n"
REPLAN_BUDGET_S = 30.0
#: the figures of a re-plan that are wall times
WALL_TIMES = ("latency_ms", "plan_ms", "solve_ms")


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    live = Server(tmp_path_factory.mktemp("simulate-server"),
                  {"RKSP_REPLAN_BUDGET_S": str(REPLAN_BUDGET_S)})
    live.start()
    yield live
    live.stop()


@pytest.fixture(scope="module")
def problem() -> PlanningProblem:
    built = build_problem(copy.deepcopy(HIDDEN_ROCK))
    assert isinstance(built, PlanningProblem)
    return built


class Recording(RemotePlanner):
    """A :class:`RemotePlanner` that keeps every result a re-plan returned."""

    returned: list[ReplanResult]

    def replan(self, trajectory: Trajectory, version: int, t_now: float,
               update: ObstacleUpdate) -> ReplanResult:
        result = super().replan(trajectory, version, t_now, update)
        self.returned = [*getattr(self, "returned", []), result]
        return result


class Flown:
    """The two missions: the in-process one's run file and the console script's output
    and plot; the remote one's result, its planner and client."""

    def __init__(self, run: dict[str, Any], stdout: str, plot: Path, remote: MissionResult,
                 planner: Recording, client: PlannerClient) -> None:
        self.run, self.stdout, self.plot = run, stdout, plot
        self.remote, self.planner, self.client = remote, planner, client


@pytest.fixture(scope="module")
def flown(server: Server, problem: PlanningProblem,
          tmp_path_factory: pytest.TempPathFactory) -> Iterator[Flown]:
    folder = tmp_path_factory.mktemp("missions")
    scenario = folder / "rock.json"
    scenario.write_text(json.dumps(HIDDEN_ROCK), encoding="utf-8")
    run, plot = folder / "run.json", folder / "run.png"
    local = subprocess.Popen(
        [sys.executable, "-m", "rksp.service.cli", "simulate", str(scenario), "--no-refine",
         "--replan-budget", str(REPLAN_BUDGET_S), "-o", str(run), "--plot", str(plot)],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with PlannerClient(server.url) as client:
            planner = Recording(client, HIDDEN_ROCK, problem, refine=False)
            remote = fly_mission(problem, planner, 0)
            stdout, stderr = local.communicate(timeout=600)
            assert local.returncode == 0, stderr
            yield Flown(json.loads(run.read_text(encoding="utf-8")), stdout, plot, remote,
                        planner, client)
    finally:
        if local.poll() is None:
            local.kill()
            local.wait()


def _without_wall_times(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _without_wall_times(v) for k, v in value.items() if k not in WALL_TIMES}
    if isinstance(value, list):
        return [_without_wall_times(v) for v in value]
    return value


def _samples(run: dict[str, Any]) -> np.ndarray:
    return np.array([[s["t"], *s["position"], *s["attitude"], *s["velocity"], *s["rates"]]
                     for s in run["executed"]])


def test_simulate_writes_the_run_file_and_plot(flown: Flown) -> None:
    assert flown.stdout.startswith("REACHED: 1 re-plan calls, 1 local paths re-planned")
    assert "unknown obstacle rock detected: REPLANNED (autopilot_detour" in flown.stdout
    run = flown.run
    assert {"status", "executed", "replans", "stats", "scenario", "plot"} <= set(run)
    assert run["status"] == "REACHED" and run["scenario"] == HIDDEN_ROCK
    assert run["stats"]["replanned_local_paths"] == 1
    assert len(run["plot"]["sections"]) == 1
    assert flown.plot.read_bytes()[:8] == PNG


def test_the_mission_through_the_server_has_the_in_process_outcome(flown: Flown) -> None:
    local, remote = flown.run, flown.remote.to_json()
    assert remote["status"] == local["status"] == "REACHED"
    assert _without_wall_times(remote["replans"]) == _without_wall_times(local["replans"])
    for name in ("replanned_local_paths", "offspring_vertices", "initial_path_length_m"):
        assert remote["stats"][name] == local["stats"][name], name
    for name in ("path_cost_m", "duration_s"):
        assert remote["stats"][name] == pytest.approx(local["stats"][name], abs=1e-3), name
    assert remote["stats"]["flyability"]["passed"] and local["stats"]["flyability"]["passed"]
    ours, theirs = _samples(remote), _samples(local)
    assert ours.shape == theirs.shape
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-4)
    assert len(flown.remote.sections) == len(local["plot"]["sections"]) == 1


def test_the_spliced_plan_is_the_stored_version(flown: Flown) -> None:
    planner, client = flown.planner, flown.client
    assert planner.fetched_versions == [], "every answer was spliced onto the held plan"
    repaired = [r for r in planner.returned if r.status.value == "REPLANNED"]
    assert len(repaired) == 1 and planner.plan_id is not None
    stored = trajectory_of(client.get(planner.plan_id, repaired[0].version).trajectory,
                           water=False)
    spliced = repaired[0].trajectory
    np.testing.assert_array_equal(spliced.t, stored.t)
    np.testing.assert_array_equal(spliced.states, stored.states)
    np.testing.assert_array_equal(spliced.controls, stored.controls)


def test_the_remote_re_plan_figures_are_the_library_s_types(flown: Flown) -> None:
    result = next(r for r in flown.planner.returned if r.status.value == "REPLANNED")
    stats = result.stats
    assert stats.section_t is not None and stats.section_t[0] < stats.section_t[1]
    assert stats.conflict is not None and stats.conflict.cp1_t > stats.conflict.ls_t
    assert stats.flyability is not None and stats.flyability.passed
    assert stats.flyability.check("pitch").passed
    assert result.tried and result.tried[0].succeeded
    assert result.method in (ReplanMethod.AUTOPILOT_DETOUR,
                             ReplanMethod.LOCAL_KINODYNAMIC_PLANNING), result.tried
    assert json_value(stats)["section_t"] == list(stats.section_t)


def test_a_session_is_sent_only_what_is_new_to_it(problem: PlanningProblem) -> None:
    planner = RemotePlanner(PlannerClient("http://127.0.0.1:9"), HIDDEN_ROCK, problem)
    rock = problem.scenario.unknown_obstacles[0]
    first = planner._changes(ObstacleUpdate(static=(rock,)))
    assert [o["id"] for o in first["add"]] == ["rock"] and first["update"] == []
    planner._sent["rock"] = first["add"][0]
    again = planner._changes(ObstacleUpdate(static=(rock,)))
    assert again["add"] == [] and again["update"] == []
    moved = copy.copy(rock)
    object.__setattr__(moved, "center", rock.center + 1.0)
    assert [o["id"] for o in planner._changes(ObstacleUpdate(static=(moved,)))["update"]] \
        == ["rock"]
