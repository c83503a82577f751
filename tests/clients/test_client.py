"""The client SDK against a real ``rksp serve`` (a subprocess on loopback).

Plan open-water through both clients, fetch its versions, stream its events,
re-plan with a sphere dropped on the path (a new version; the old one is now a
``VersionConflict``), cancel, and the errors of unknown plans, malformed
scenarios and wrong keys; the wire models match the server's OpenAPI schema.
"""

from __future__ import annotations

import asyncio
import json
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from pydantic import BaseModel
from pydantic.json_schema import JsonSchemaMode

from rksp.planner.core.scenario import builtin_scenario
from rksp_client import (
    AsyncPlannerClient,
    InvalidRequest,
    NotFound,
    Plan,
    PlanAccepted,
    PlannerClient,
    PlanNotReady,
    Unauthorized,
    VersionConflict,
    _transport,
    trajectory_arrays,
)
from rksp_client import types as wire
from rksp_client._sse import SSEDecoder
from rksp_client.types import SphereUpdate
from tests.service.live import Server


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    running = Server(tmp_path_factory.mktemp("rksp-client"))
    running.start()
    yield running
    running.stop()


@pytest.fixture(scope="module")
def client(server: Server) -> Iterator[PlannerClient]:
    with PlannerClient(server.url) as planner:
        yield planner


@pytest.fixture(scope="module")
def planned(client: PlannerClient) -> Plan:
    return client.plan(builtin_scenario("open-water"), seed=1)


def test_a_sync_plan_waits_for_the_refined_version(client: PlannerClient,
                                                   planned: Plan) -> None:
    assert isinstance(planned, Plan)
    assert planned.status == "EXACT" and planned.version == 2
    assert planned.refinement == "REFINED"
    first = client.get(planned.plan_id, version=1)
    assert first.version == 1 and first.refinement == "NOT_REQUESTED"
    latest = client.get(planned.plan_id)
    assert latest.version == 2 and len(latest.trajectory) == len(planned.trajectory)
    arrays = trajectory_arrays(latest)
    n = len(latest.trajectory)
    assert arrays["t"].shape == (n,) and arrays["position"].shape == (n, 3)
    assert arrays["controls"].shape == (n, 3)
    assert np.all(np.diff(arrays["t"]) > 0.0)


def test_a_scenario_file_plans_and_its_events_end_with_done(
        client: PlannerClient, tmp_path: Path) -> None:
    path = tmp_path / "open-water.json"
    path.write_text(json.dumps(builtin_scenario("open-water")))
    accepted = client.plan(path, seed=3, wait=False)
    assert isinstance(accepted, PlanAccepted) and accepted.status in ("PENDING", "RUNNING")
    with client.events(accepted.plan_id) as stream:
        events = list(stream)
    names = [e["event"] for e in events]
    assert names[-1] == "done" and names.count("done") == 1
    assert "first_path" in names and events[-1]["status"] == "EXACT"
    final = client.wait(accepted.plan_id, timeout=120.0)
    assert final.version == events[-1]["version"] == 2
    # a finished plan's stream is its history, ended at once; a plan named by a str path
    assert list(client.events(accepted.plan_id)) == events
    quick = client.plan(str(path), refine=False, time_budget_s=10.0)
    assert quick.status == "EXACT" and quick.version == 1


def test_the_async_client_plans_polls_streams_and_gets(server: Server) -> None:
    async def run() -> tuple[Plan, list[dict[str, Any]], Plan, list[dict[str, Any]]]:
        async with AsyncPlannerClient(server.url) as planner:
            # held 1 s only: the rest is polling until X-Plan-State says done
            final = await planner.plan(builtin_scenario("open-water"), seed=2, wait_s=1.0)
            past = [event async for event in planner.events(final.plan_id)]
            accepted = await planner.plan(builtin_scenario("open-water"), seed=4,
                                          refine=False, wait=False)
            assert isinstance(accepted, PlanAccepted)
            live = [event async for event in planner.events(accepted.plan_id)]
            return final, past, await planner.get(final.plan_id, version=1), live

    final, past, first, live = asyncio.run(run())
    assert final.status == "EXACT" and final.version == 2 and final.refinement == "REFINED"
    assert [e["event"] for e in past][-1:] == ["done"] and past[-1]["version"] == 2
    assert first.version == 1 and first.plan_id == final.plan_id
    assert live[-1]["event"] == "done" and live[-1]["status"] == "EXACT"


def test_a_replan_around_a_dropped_sphere_gives_a_new_version(client: PlannerClient,
                                                              planned: Plan) -> None:
    samples = planned.trajectory
    k = int(np.searchsorted([s.t for s in samples], 150.0))
    sphere = SphereUpdate(id="drop", type="sphere", center=samples[k].position, radius=10.0)
    answer = client.replan(planned.plan_id, planned.version, 60.0, add=[sphere])
    assert answer.status == "REPLANNED" and answer.version == planned.version + 1
    assert answer.section and answer.section[0].t <= 60.0 < answer.section[1].t
    latest = client.get(planned.plan_id)
    assert latest.version == answer.version
    positions = trajectory_arrays(latest)["position"]
    assert np.linalg.norm(positions - np.asarray(sphere.center), axis=1).min() >= 10.0
    with pytest.raises(VersionConflict) as stale:
        client.replan(planned.plan_id, planned.version, 60.0, add=[sphere.model_dump()])
    assert stale.value.status == 409 and stale.value.code == "VERSION_CONFLICT"
    assert stale.value.field == "version" and stale.value.request_id


def test_unknown_plans_are_not_found(client: PlannerClient) -> None:
    for call in (lambda: client.get("nope"), lambda: client.events("nope"),
                 lambda: client.cancel("nope"), lambda: client.get("../plan?x=1")):
        with pytest.raises(NotFound) as missing:
            call()
        assert missing.value.status == 404 and missing.value.code == "NOT_FOUND"


@pytest.mark.parametrize(("mutate", "field"), [
    (lambda b: b["goal"].update(radius=-2.0), "goal.radius"),
    (lambda b: b["start"].update(position=[1.0, "x", 3.0]), "start.position.1"),
    (lambda b: b.update(colour="red"), "colour"),
])
def test_a_malformed_scenario_is_an_invalid_request_naming_the_field(
        client: PlannerClient, mutate: Any, field: str) -> None:
    body = builtin_scenario("open-water")
    mutate(body)
    with pytest.raises(InvalidRequest) as invalid:
        client.plan(body, wait=False)
    assert invalid.value.status == 422 and invalid.value.field == field
    assert invalid.value.request_id and field in invalid.value.message


def test_a_cancelled_plan_reports_it_then_is_deleted(client: PlannerClient) -> None:
    accepted = client.plan(builtin_scenario("maze-like"), time_budget_s=120.0, wait=False)
    time.sleep(1.0)
    assert client.cancel(accepted.plan_id) == "CANCELLED"
    assert client.wait(accepted.plan_id, timeout=30.0).status == "CANCELLED"
    assert client.cancel(accepted.plan_id) == "DELETED"
    with pytest.raises(NotFound):
        client.get(accepted.plan_id)


def test_a_server_with_keys_refuses_a_wrong_one(tmp_path_factory: pytest.TempPathFactory,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    keyed = Server(tmp_path_factory.mktemp("rksp-client-keys"), {"RKSP_API_KEYS": "alpha"})
    keyed.start()
    try:
        scenario = builtin_scenario("open-water")
        for key in ("gamma", None):
            with PlannerClient(keyed.url, api_key=key) as wrong, \
                    pytest.raises(Unauthorized) as refused:
                wrong.plan(scenario, wait=False)
            assert refused.value.status == 401 and refused.value.code == "UNAUTHORIZED"
        monkeypatch.setenv("RKSP_URL", keyed.url)
        monkeypatch.setenv("RKSP_API_KEY", "alpha")
        with PlannerClient() as right:
            plan = right.plan(scenario, refine=False, time_budget_s=10.0)
            assert plan.status == "EXACT"
            assert right.get(plan.plan_id).version == 1
    finally:
        keyed.stop()


#: the wire models and the mode their schema is in (requests validated, answers sent)
MODELS: list[tuple[type[BaseModel], JsonSchemaMode]] = [
    (wire.PlanRequest, "validation"), (wire.PlanOptions, "validation"),
    (wire.ReplanRequest, "validation"), (wire.Plan, "serialization"),
    (wire.PlanAccepted, "serialization"), (wire.ReplanResponse, "serialization"),
    (wire.ErrorBody, "serialization")]


def test_the_wire_models_match_the_servers_openapi_schema(server: Server) -> None:
    components = httpx.get(f"{server.url}/openapi.json", timeout=30.0).json()[
        "components"]["schemas"]
    compared = set()
    for model, mode in MODELS:
        schema = model.model_json_schema(mode=mode)
        for name, part in [(model.__name__, schema), *schema.get("$defs", {}).items()]:
            assert name in components, name
            theirs = components[name]
            assert sorted(part.get("properties", {})) == sorted(theirs.get("properties", {})), \
                name
            assert sorted(part.get("required", [])) == sorted(theirs.get("required", [])), name
            compared.add(name)
    assert {"PlanRequest", "PlanOptions", "ReplanRequest", "Plan", "Sample"} <= compared


# without a server: polling, event decoding, scenario forms, numpy missing

PLAN = {"plan_id": "p1", "version": 1, "status": "EXACT", "refinement": "NOT_REQUESTED",
        "message": "", "trajectory": [], "waypoints": [], "stats": {}}
ACCEPTED = {"plan_id": "p1", "status": "RUNNING", "location": "/plans/p1"}


def test_wait_honours_retry_after_until_the_plan_is_done(
        monkeypatch: pytest.MonkeyPatch) -> None:
    slept: list[float] = []
    monkeypatch.setattr(_transport, "sleep", slept.append)
    answers = iter([httpx.Response(202, json=ACCEPTED, headers={"Retry-After": "3"}),
                    httpx.Response(200, json=PLAN, headers={"X-Plan-State": "running"}),
                    httpx.Response(200, json={**PLAN, "version": 2},
                                   headers={"X-Plan-State": "done"})])
    http = httpx.Client(transport=httpx.MockTransport(lambda request: next(answers)))
    with PlannerClient("http://planner.test", http_client=http, poll_interval_s=0.25) as c:
        assert c.wait("p1", timeout=60.0).version == 2
        assert slept == [3.0, 0.25]
    http_202 = httpx.Client(transport=httpx.MockTransport(
        lambda request: httpx.Response(202, json=ACCEPTED, headers={"Retry-After": "1"})))
    with PlannerClient("http://planner.test", http_client=http_202) as c:
        with pytest.raises(PlanNotReady) as early:
            c.get("p1")
        assert early.value.plan_id == "p1" and early.value.retry_after_s == 1.0
        with pytest.raises(PlanNotReady, match="still in work"):
            c.wait("p1", timeout=0.0)


def test_the_event_decoder_takes_the_services_stream() -> None:
    decoder = SSEDecoder()
    lines = ["event: progress", 'data: {"event": "progress", "vertices": 3}', "",
             ": keep-alive", "", "event: note", "data: not", "data: json", "",
             "data: [1, 2]", "", "id: 7", "retry: 10", "event: done",
             'data: {"event": "done", "status": "EXACT"}']
    events = [e for e in [*map(decoder.feed, lines), decoder.flush()] if e is not None]
    assert events == [{"event": "progress", "vertices": 3},
                      {"event": "note", "data": "not\njson"},
                      {"event": "message", "data": [1, 2]},
                      {"event": "done", "status": "EXACT"}]
    assert decoder.flush() is None


def test_scenarios_come_as_models_dicts_json_text_or_files(tmp_path: Path) -> None:
    bodies: list[dict[str, Any]] = []

    def handler(request: httpx.Request) -> httpx.Response:
        bodies.append(json.loads(request.content))
        return httpx.Response(202, json=ACCEPTED)

    scenario = builtin_scenario("open-water")
    path = tmp_path / "s.json"
    path.write_text(json.dumps(scenario))
    http = httpx.Client(transport=httpx.MockTransport(handler))
    with PlannerClient("http://planner.test", http_client=http) as c:
        for form in (wire.Scenario.model_validate(scenario), scenario, json.dumps(scenario),
                     path, str(path)):
            c.plan(form, wait=False, seed=5, speed=1.2)
        with pytest.raises(ValueError, match="options"):
            c.plan({**scenario, "options": {"seed": 1}})
    assert len(bodies) == 5
    assert all(b["options"] == {"seed": 5, "time_budget_s": 30.0, "refine": True,
                                "wait_s": 0.0, "objective": "cruise", "speed": 1.2}
               for b in bodies)
    assert all(b["goal"] == scenario["goal"] for b in bodies)


def test_trajectory_arrays_name_numpy_when_it_is_missing(
        monkeypatch: pytest.MonkeyPatch) -> None:
    plan = Plan.model_validate(PLAN)
    assert trajectory_arrays(plan)["position"].shape == (0, 3)
    monkeypatch.setitem(sys.modules, "numpy", None)
    with pytest.raises(ImportError, match="numpy"):
        trajectory_arrays(plan)
