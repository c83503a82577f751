""":class:`~rksp.service.remote.RemotePlanner` against a service that answers a repair at
once and stores its refinement after (``refinement_follows``), through
``httpx.MockTransport``: the refined version is waited for and flown; one that does not
come in time leaves the repair; a refined version stored after that (the vehicle's
version stale, 409) is re-planned on."""

from __future__ import annotations

import copy
import json
from collections.abc import Callable
from typing import Any

import httpx
import numpy as np
import pytest

from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.lrk.update import ObstacleUpdate
from rksp.service import remote
from rksp.service.remote import RemotePlanner, trajectory_of
from rksp_client import PlannerClient
from rksp_client.types import Sample
from tests.service.test_cli import HIDDEN_ROCK

URL = "http://planner.test"


def samples(t0: float, n: int, y: float) -> list[dict[str, Any]]:
    """``n`` samples 0.1 s apart from ``t0`` s, heading north at ``y`` m east."""
    tr = Trajectory(t0 + 0.1 * np.arange(n), np.tile(
        [0.0, y, 15.0, 0, 0, 0, 1.5, 0, 0, 0, 0, 0], (n, 1)), np.zeros((n, 3)))
    tr.states[:, 0] = 30.0 + 0.15 * np.arange(n)
    return tr.to_samples()


HELD = samples(0.0, 40, 200.0)
REPAIRED = samples(1.0, 30, 201.0)     # from the held plan's sample at t = 1 s...
REPAIRED[0] = HELD[10]                 # ...which it starts on (the splice point)
REFINED = HELD[:10] + samples(1.0, 25, 202.0)
STATS = {"latency_ms": 12.0, "plan_ms": 8.0, "section_t": [5.0, 9.0], "tried": [
    {"method": "local_kinodynamic_planning", "succeeded": True, "reason": ""}]}


def answer(version: int, follows: bool) -> dict[str, Any]:
    return {"plan_id": "p1", "version": version, "status": "REPLANNED",
            "method": "local_kinodynamic_planning", "section_from_t": 1.0,
            "section": REPAIRED, "stats": STATS, "refinement_follows": follows}


def plan_body(version: int, trajectory: list[dict[str, Any]]) -> dict[str, Any]:
    return {"plan_id": "p1", "version": version, "status": "EXACT", "refinement":
            "NOT_REQUESTED", "message": "goal reached", "trajectory": trajectory,
            "waypoints": [], "stats": {"replan": {**STATS, "refinement": {
                "status": "REFINED", "reason": "", "before_s": 4.0, "after_s": 3.5}}}}


def not_found() -> httpx.Response:
    return httpx.Response(404, json={"error": {"code": "NOT_FOUND", "message": "no such"
                                               " version", "field": "version"}})


@pytest.fixture()
def problem() -> PlanningProblem:
    built = build_problem(copy.deepcopy(HIDDEN_ROCK))
    assert isinstance(built, PlanningProblem)
    return built


def planner(problem: PlanningProblem, handler: Callable[[httpx.Request], httpx.Response],
            wait_s: float = 5.0) -> RemotePlanner:
    client = PlannerClient(URL, http_client=httpx.Client(transport=httpx.MockTransport(
        handler)), max_retries=0)
    made = RemotePlanner(client, HIDDEN_ROCK, problem, refinement_wait_s=wait_s)
    made.plan_id = "p1"
    return made


def held() -> Trajectory:
    return trajectory_of([Sample.model_validate(s) for s in HELD], water=False)


def test_a_refinement_that_follows_is_waited_for_and_flown(
        problem: PlanningProblem, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(remote, "REFINEMENT_POLL_S", 0.01)
    looks: list[str] = []

    def handler(request: httpx.Request) -> httpx.Response:
        if request.method == "POST":
            return httpx.Response(200, json=answer(2, follows=True))
        looks.append(str(request.url))
        return not_found() if len(looks) < 3 else httpx.Response(200, json=plan_body(
            3, REFINED))

    result = planner(problem, handler).replan(held(), 1, 1.0, ObstacleUpdate())
    assert looks == [f"{URL}/plans/p1?version=3"] * 3
    assert result.version == 3 and result.status.value == "REPLANNED"
    assert np.allclose(result.trajectory.states[-1, 1], 202.0), "the refined plan is flown"
    assert result.stats.refinement is not None and result.stats.refinement.after_s == 3.5


def test_a_refinement_that_does_not_come_leaves_the_repair(
        problem: PlanningProblem, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(remote, "REFINEMENT_POLL_S", 0.01)

    def handler(request: httpx.Request) -> httpx.Response:
        return (httpx.Response(200, json=answer(2, follows=True))
                if request.method == "POST" else not_found())

    made = planner(problem, handler, wait_s=0.1)
    result = made.replan(held(), 1, 1.0, ObstacleUpdate())
    assert result.version == 2 and made.unrefined == [2]
    assert made.fetched_versions == [], "spliced on the held plan's sample at t = 1 s"
    np.testing.assert_array_equal(result.trajectory.states[:11], held().states[:11])
    assert np.allclose(result.trajectory.states[11:, 1], 201.0), "then the section"
    assert len(result.trajectory.t) == 10 + len(REPAIRED)
    assert result.stats.section_t == (5.0, 9.0)
    assert result.tried[0].method.value == "local_kinodynamic_planning"


def test_a_stale_version_is_re_planned_on_the_latest(problem: PlanningProblem) -> None:
    sent: list[int] = []

    def handler(request: httpx.Request) -> httpx.Response:
        if request.method == "POST":
            sent.append(json.loads(request.content)["version"])
            if len(sent) == 1:
                return httpx.Response(409, json={"error": {
                    "code": "VERSION_CONFLICT", "message": "version 2 is stale",
                    "field": "version"}})
            return httpx.Response(200, json=answer(4, follows=False))
        return httpx.Response(200, json=plan_body(3, REFINED),
                              headers={"X-Plan-State": "done"})

    result = planner(problem, handler).replan(held(), 2, 1.0, ObstacleUpdate())
    assert sent == [2, 3], "sent again on the latest version"
    assert result.version == 4
