"""Malformed requests against a real server: each gets its HTTP code, error code and field.

One ``rksp serve`` in a subprocess (one worker, its own data directory, the default
20 MB body limit) answers a table of bad requests.  Every error body is exactly
``{"error": {"code", "message", "field", "request_id"}}``, its ``request_id`` is the
``X-Request-ID`` header, and no answer is a 500.  Planning outcomes (a start inside an
obstacle, ``arrive_by_s`` with ``cruise``) are not errors: 200 with the plan's status.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from rksp.planner.core.scenario import builtin_scenario
from rksp.service.launch import ServerProcess as Server

ROOT = Path(__file__).resolve().parents[2]
JSON = {"content-type": "application/json"}


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    running = Server(tmp_path_factory.mktemp("rksp-bad-input"))
    running.start()
    yield running
    running.stop()


@pytest.fixture(scope="module")
def client(server: Server) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=server.url, timeout=120.0) as http:
        yield http


# --- the bodies ------------------------------------------------------------------------

def scenario(**options: Any) -> dict[str, Any]:
    """The built-in open-water scenario (a copy), with ``options`` when given."""
    body = copy.deepcopy(builtin_scenario("open-water"))
    if options:
        body["options"] = options
    return body


def edited(edit: Callable[[dict[str, Any]], Any], **options: Any) -> dict[str, Any]:
    body = scenario(**options)
    edit(body)
    return body


def nan_text(edit: Callable[[dict[str, Any]], Any]) -> bytes:
    """The edited scenario as JSON text with ``NaN``/``Infinity`` literals (json.dumps
    writes them unless ``allow_nan=False``; httpx's ``json=`` refuses them)."""
    return json.dumps(edited(edit), allow_nan=True).encode()


def huge_exponent() -> bytes:
    text = json.dumps(scenario())
    marker = '"goal": {"position": [370.0, 370.0, 15.0], "radius": 10.0}'
    assert marker in text
    return text.replace(marker, marker.replace("10.0", "1e400")).encode()


def obstacles(n: int) -> list[dict[str, Any]]:
    return [{"type": "sphere", "center": [1000.0 + i, 1000.0, 10.0], "radius": 1.0}
            for i in range(n)]


def big_body() -> bytes:
    """A 50 MB JSON body (a valid scenario but for its size)."""
    body = scenario()
    body["description"] = "x" * 50_000_000
    return json.dumps(body).encode()


def chunks(data: bytes, size: int = 1 << 20) -> Iterator[bytes]:
    """``data`` streamed: httpx sends it chunked, with no Content-Length."""
    for i in range(0, len(data), size):
        yield data[i:i + size]


def sphere(**fields: Any) -> dict[str, Any]:
    return {"id": "s9", "type": "sphere", "center": [100.0, 100.0, 10.0], "radius": 5.0,
            **fields}


# --- the table -------------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    """A request and its expected answer: the HTTP ``status``; for an error, its ``code``
    (None: not checked) and ``field``; for a 200 plan, its ``plan_status`` and a text its
    ``message`` must contain."""

    method: str
    path: str
    status: int
    code: str | None = None
    field: str | None = None
    body: Callable[[], Any] | None = None           # a JSON value, sent with json=
    content: Callable[[], Any] | None = None        # raw bytes (or an iterator: chunked)
    params: dict[str, Any] | None = None
    headers: dict[str, str] | None = None
    plan_status: str | None = None
    message_has: str | None = None


def post_plan(status: int, code: str | None = None, field: str | None = None,
              **kw: Any) -> Case:
    return Case("POST", "/plan", status, code, field, **kw)


def invalid(field: str, path: str = "/plan", **kw: Any) -> Case:
    return Case("POST", path, 422, "INVALID_REQUEST", field, **kw)


CASES: dict[str, Case] = {
    # non-finite numbers (NaN, Infinity are not JSON, but Python's json reads them)
    "nan-radius": invalid("goal.radius", content=lambda: nan_text(
        lambda b: b["goal"].update(radius=float("nan")))),
    "nan-coordinate": invalid("start.position.0", content=lambda: nan_text(
        lambda b: b["start"]["position"].__setitem__(0, float("nan")))),
    "infinity-radius": invalid("goal.radius", content=lambda: nan_text(
        lambda b: b["goal"].update(radius=float("inf")))),
    "minus-infinity-budget": invalid("options.time_budget_s", content=lambda: nan_text(
        lambda b: b.update(options={"time_budget_s": float("-inf")}))),
    "1e400-radius": invalid("goal.radius", content=huge_exponent),
    # wrong types
    "string-radius": invalid("goal.radius", body=lambda: edited(
        lambda b: b["goal"].update(radius="10"))),
    "boolean-radius": invalid("goal.radius", body=lambda: edited(
        lambda b: b["goal"].update(radius=True))),
    "object-for-obstacle-list": invalid("obstacles", body=lambda: edited(
        lambda b: b.update(obstacles={"s1": {"type": "sphere"}}))),
    "object-for-position": invalid("start.position", body=lambda: edited(
        lambda b: b["start"].update(position={"x": 1, "y": 2, "z": 3}))),
    "float-seed": invalid("options.seed", body=lambda: scenario(seed=1.5)),
    # unknown fields
    "unknown-top-level": invalid("colour", body=lambda: edited(
        lambda b: b.update(colour="red"))),
    "unknown-in-goal": invalid("goal.colour", body=lambda: edited(
        lambda b: b["goal"].update(colour="red"))),
    "unknown-in-options": invalid("options.colour", body=lambda: scenario(colour="red")),
    "unknown-in-obstacle": invalid("obstacles.0.colour", body=lambda: edited(
        lambda b: b["obstacles"][0].update(colour="red"))),
    # values out of range
    "negative-goal-radius": invalid("goal.radius", body=lambda: edited(
        lambda b: b["goal"].update(radius=-1.0))),
    "negative-obstacle-radius": invalid("obstacles.0.radius", body=lambda: edited(
        lambda b: b["obstacles"][0].update(radius=-1.0))),
    "4-vector-position": invalid("start.position", body=lambda: edited(
        lambda b: b["start"].update(position=[30.0, 30.0, 10.0, 1.0]))),
    "20001-obstacles": invalid("obstacles", body=lambda: edited(
        lambda b: b.update(obstacles=obstacles(20_001)))),
    "65-char-obstacle-id": invalid("obstacles.0.id", body=lambda: edited(
        lambda b: b["obstacles"][0].update(id="x" * 65))),
    "unknown-objective": invalid("options.objective", body=lambda: scenario(
        objective="fastest")),
    "unknown-obstacle-type": invalid("obstacles.0", body=lambda: edited(
        lambda b: b["obstacles"][0].update(type="torus"))),
    "ragged-current-grid": invalid("current.velocity.0.1", body=lambda: edited(
        lambda b: b.update(current={
            "type": "grid", "origin": [0, 0, 0], "spacing": [100, 100, 20],
            "velocity": [[[[0, 0, 0], [0, 0, 0]], [[0, 0, 0]]],
                         [[[0, 0, 0], [0, 0, 0]], [[0, 0, 0], [0, 0, 0]]]]}))),
    # bodies that are not a scenario at all
    "50MB-body": post_plan(413, "PAYLOAD_TOO_LARGE", "body", content=big_body),
    "50MB-body-chunked": post_plan(413, "PAYLOAD_TOO_LARGE", "body",
                                   content=lambda: chunks(big_body())),
    "invalid-json": invalid("body", content=lambda: b'{"bounds": {"min": [0, 0, 0]'),
    "invalid-utf8": invalid("body", content=lambda: b'{"name": "\xff\xfe"}'),
    "deeply-nested-json": invalid("body", content=lambda: b"[" * 100_000 + b"]" * 100_000),
    "empty-body": invalid("body", content=lambda: b""),
    "array-body": invalid("body", content=lambda: b"[]"),
    "null-body": invalid("body", content=lambda: b"null"),
    # planning outcomes are statuses of a 200, not errors
    "start-inside-obstacle": post_plan(200, body=lambda: edited(
        lambda b: b["start"].update(position=b["obstacles"][0]["center"]), wait_s=60.0),
        plan_status="INVALID_START", message_has="start.position"),
    "arrive-by-with-cruise": post_plan(200, body=lambda: scenario(
        objective="cruise", arrive_by_s=300.0, wait_s=60.0),
        plan_status="INVALID_PROBLEM", message_has="arrive_by_s"),
    # /replan and /plans
    "replan-unknown-plan": Case("POST", "/replan", 404, "NOT_FOUND", "plan_id",
                                body=lambda: {"plan_id": "no-such-plan", "version": 1,
                                              "t": 0.0}),
    "replan-version-0": invalid("version", "/replan", body=lambda: {
        "plan_id": "no-such-plan", "version": 0, "t": 0.0}),
    "replan-string-version": invalid("version", "/replan", body=lambda: {
        "plan_id": "no-such-plan", "version": "1", "t": 0.0}),
    "replan-add-without-id": invalid("add.0.id", "/replan", body=lambda: {
        "plan_id": "no-such-plan", "version": 1, "t": 0.0,
        "add": [{"type": "sphere", "center": [0, 0, 0], "radius": 1.0}]}),
    "replan-add-65-char-id": invalid("add.0.id", "/replan", body=lambda: {
        "plan_id": "no-such-plan", "version": 1, "t": 0.0, "add": [sphere(id="x" * 65)]}),
    "replan-empty-body": invalid("body", "/replan", content=lambda: b""),
    "get-unknown-plan": Case("GET", "/plans/no-such-plan", 404, "NOT_FOUND", "plan_id"),
    "get-unknown-plan-own-request-id": Case("GET", "/plans/no-such-plan", 404, "NOT_FOUND",
                                            "plan_id", headers={"X-Request-ID": "mine-42"}),
    "get-version-0": Case("GET", "/plans/no-such-plan", 422, "INVALID_REQUEST", "version",
                          params={"version": 0}),
    "get-version-not-a-number": Case("GET", "/plans/no-such-plan", 422, "INVALID_REQUEST",
                                     "version", params={"version": "abc"}),
    # beyond what a store can hold: a malformed query, named (it was a 500 once)
    "get-version-beyond-int64": Case("GET", "/plans/no-such-plan", 422, "INVALID_REQUEST",
                                     "version", params={"version": str(2**63)}),
    # routes and methods the service does not have: still the one error body
    "unknown-route": Case("GET", "/no-such-route", 404, "NOT_FOUND"),
    "wrong-method": Case("DELETE", "/plan", 405),
}


def error_of(response: httpx.Response) -> dict[str, Any]:
    """The error of an error response, checked to be exactly the service's one shape."""
    body = response.json()
    assert isinstance(body, dict) and set(body) == {"error"}, body
    error = body["error"]
    assert set(error) == {"code", "message", "field", "request_id"}, error
    assert isinstance(error["code"], str) and isinstance(error["message"], str), error
    assert error["message"], error
    return dict(error)


@pytest.mark.parametrize("name", list(CASES))
def test_a_bad_request_gets_its_code_and_field(client: httpx.Client, name: str) -> None:
    case = CASES[name]
    kwargs: dict[str, Any] = {"params": case.params, "headers": dict(case.headers or {})}
    if case.body is not None:
        kwargs["json"] = case.body()
    elif case.content is not None:
        kwargs["content"] = case.content()
        kwargs["headers"].update(JSON)
    response = client.request(case.method, case.path, **kwargs)
    got = f"{case.method} {case.path} -> {response.status_code}: {response.text[:500]}"
    assert response.status_code < 500, got
    assert response.status_code == case.status, got
    request_id = response.headers.get("X-Request-ID")
    assert request_id, got
    if case.headers and "X-Request-ID" in case.headers:
        assert request_id == case.headers["X-Request-ID"], got
    if case.status == 200:
        plan = response.json()
        assert plan["status"] == case.plan_status, got
        assert plan["trajectory"] == [], got
        assert case.message_has is not None and case.message_has in plan["message"], got
        return
    error = error_of(response)
    assert error["request_id"] == request_id, got
    if case.code is not None:
        assert error["code"] == case.code, got
    assert error["field"] == case.field, got


# --- a stale version, which needs a plan -----------------------------------------------

@pytest.fixture(scope="module")
def planned(client: httpx.Client) -> dict[str, Any]:
    """A plan of open-water (the first path only, no NPO: it takes a second)."""
    response = client.post("/plan", json=scenario(seed=1, refine=False, wait_s=120.0))
    assert response.status_code == 200, response.text
    plan = dict(response.json())
    assert plan["status"] == "EXACT" and plan["version"] == 1, plan["message"]
    return plan


def test_a_second_replan_of_the_same_version_is_a_409(client: httpx.Client,
                                                      planned: dict[str, Any]) -> None:
    samples = planned["trajectory"]
    k = int(np.searchsorted([s["t"] for s in samples], 150.0))
    body = {"plan_id": planned["plan_id"], "version": planned["version"], "t": 60.0,
            "add": [sphere(id="drop", center=samples[k]["position"], radius=10.0)]}
    first = client.post("/replan", json=body)
    assert first.status_code == 200, first.text
    assert first.json()["status"] == "REPLANNED", first.text
    assert first.json()["version"] == planned["version"] + 1
    second = client.post("/replan", json=body)
    assert second.status_code == 409, second.text
    error = error_of(second)
    assert error["code"] == "VERSION_CONFLICT" and error["field"] == "version", error
    assert error["request_id"] == second.headers["X-Request-ID"]


def test_a_version_the_plan_does_not_have_is_a_404(client: httpx.Client,
                                                   planned: dict[str, Any]) -> None:
    response = client.get(f"/plans/{planned['plan_id']}", params={"version": 99})
    assert response.status_code == 404, response.text
    error = error_of(response)
    assert error["code"] == "NOT_FOUND" and error["request_id"] == response.headers[
        "X-Request-ID"]



def test_a_plan_that_ends_while_its_answer_is_made_is_never_a_500(
        client: httpx.Client) -> None:
    # rejected at once (a deadline sooner than the straight line): the job can end
    # between the wait for it and the look at it, which once gave a 500 (schemathesis)
    body = scenario(wait_s=0.0, speed=10.0, arrive_by_s=5e-324)
    for _ in range(8):
        response = client.post("/plan", json=body)
        assert response.status_code in (200, 202), response.text
        if response.status_code == 200:
            assert response.json()["status"] == "INVALID_PROBLEM"
