"""The client's errors and retries, without a server (``httpx.MockTransport``).

Every error code to its class (unknown ones to :class:`APIError`); 503 and 429
retried after ``Retry-After``, else after a bounded full-jitter backoff;
connection errors retried, then :class:`APIConnectionError`; a request that
may have been handled (``POST /replan``, ``POST /plan``, ``DELETE``) never
repeated after a read timeout; the HTTP timeouts of each call.
"""

from __future__ import annotations

import asyncio
import random
from collections.abc import Callable
from typing import Any

import httpx
import pytest

from rksp_client import (
    APIConnectionError,
    APIError,
    APIResponseValidationError,
    APITimeoutError,
    AsyncPlannerClient,
    InternalServerError,
    InvalidRequest,
    MethodNotAllowed,
    NotFound,
    Overloaded,
    PayloadTooLarge,
    PlanAccepted,
    PlannerClient,
    Unauthorized,
    VersionConflict,
    _transport,
)
from rksp_client._transport import MAX_RETRY_AFTER_S, RetryPolicy
from rksp_client.errors import error_from_response, retry_after_s

Handler = Callable[[httpx.Request], httpx.Response]
SCENARIO = {"bounds": {"min": [0, 0, 0], "max": [400, 400, 50]},
            "start": {"position": [30, 30, 10]}, "goal": {"position": [370, 370, 15],
                                                           "radius": 10.0}}
ACCEPTED = {"plan_id": "p1", "status": "RUNNING", "location": "/plans/p1"}


def error(status: int, code: str, field: str | None = None,
          headers: dict[str, str] | None = None) -> httpx.Response:
    """A response with the service's error body."""
    body = {"error": {"code": code, "message": f"{code} happened", "field": field,
                      "request_id": "rid-1"}}
    return httpx.Response(status, json=body, headers=headers)


def mock(handler: Handler, **options: Any) -> PlannerClient:
    """A client whose requests go to ``handler``."""
    http = httpx.Client(transport=httpx.MockTransport(handler))
    return PlannerClient("http://planner.test", http_client=http, **options)


def sequence(*answers: httpx.Response | Exception) -> tuple[Handler, list[httpx.Request]]:
    """A handler giving ``answers`` in turn (the last one again and again), and the
    requests it saw."""
    seen: list[httpx.Request] = []

    def handler(request: httpx.Request) -> httpx.Response:
        seen.append(request)
        answer = answers[min(len(seen), len(answers)) - 1]
        if isinstance(answer, Exception):
            raise answer
        return answer

    return handler, seen


@pytest.fixture
def sleeps(monkeypatch: pytest.MonkeyPatch) -> list[float]:
    """The pauses the clients asked for (none is slept)."""
    slept: list[float] = []

    async def record(seconds: float) -> None:
        slept.append(seconds)

    monkeypatch.setattr(_transport, "sleep", slept.append)
    monkeypatch.setattr(_transport, "async_sleep", record)
    return slept


@pytest.mark.parametrize(("status", "code", "cls"), [
    (422, "INVALID_REQUEST", InvalidRequest), (413, "PAYLOAD_TOO_LARGE", PayloadTooLarge),
    (404, "NOT_FOUND", NotFound), (401, "UNAUTHORIZED", Unauthorized),
    (409, "VERSION_CONFLICT", VersionConflict), (503, "OVERLOADED", Overloaded),
    (405, "METHOD_NOT_ALLOWED", MethodNotAllowed), (500, "INTERNAL", InternalServerError),
    (418, "TEAPOT", APIError),
])
def test_each_error_code_gives_its_class(status: int, code: str, cls: type[APIError]) -> None:
    made = error_from_response(error(status, code, "goal.radius", {"Retry-After": "2"}))
    assert type(made) is cls
    assert (made.status, made.code, made.message) == (status, code, f"{code} happened")
    assert (made.field, made.request_id, made.retry_after_s) == ("goal.radius", "rid-1", 2.0)
    assert code in str(made)


def test_a_body_that_is_not_the_error_body_gives_the_class_of_its_status() -> None:
    page = httpx.Response(503, text="<html>busy</html>", headers={"X-Request-ID": "r9"})
    made = error_from_response(page)
    assert type(made) is Overloaded and made.code is None and made.request_id == "r9"
    assert type(error_from_response(httpx.Response(502, text="bad gateway"))) is APIError


@pytest.mark.parametrize(("header", "seconds"), [("0", 0.0), ("3", 3.0), ("1.5", 1.5),
                                                  ("-1", None), ("soon", None), ("inf", None)])
def test_retry_after_is_a_number_of_seconds(header: str, seconds: float | None) -> None:
    assert retry_after_s(httpx.Response(503, headers={"Retry-After": header})) == seconds


def test_a_client_raises_the_error_of_the_answer(sleeps: list[float]) -> None:
    handler, seen = sequence(error(409, "VERSION_CONFLICT", "version"))
    with mock(handler) as client, pytest.raises(VersionConflict) as conflict:
        client.replan("p1", 1, 60.0)
    assert conflict.value.field == "version" and len(seen) == 1 and sleeps == []


def test_503_is_retried_after_its_retry_after(sleeps: list[float]) -> None:
    busy = error(503, "OVERLOADED", headers={"Retry-After": "0"})
    handler, seen = sequence(busy, error(429, "SLOW_DOWN", headers={"Retry-After": "7"}),
                             httpx.Response(202, json=ACCEPTED))
    with mock(handler) as client:
        assert isinstance(client.plan(SCENARIO, wait=False), PlanAccepted)
    assert len(seen) == 3 and sleeps == [0.0, 7.0]


def test_retries_are_bounded_then_the_error_is_raised(sleeps: list[float]) -> None:
    handler, seen = sequence(error(503, "OVERLOADED", headers={"Retry-After": "0"}))
    with mock(handler, max_retries=2) as client, pytest.raises(Overloaded) as busy:
        client.get("p1")
    assert len(seen) == 3 and sleeps == [0.0, 0.0] and busy.value.retry_after_s == 0.0
    handler, seen = sequence(error(503, "OVERLOADED"))
    with mock(handler, max_retries=0) as client, pytest.raises(Overloaded):
        client.get("p1")
    assert len(seen) == 1


def test_the_backoff_is_full_jitter_exponential_and_bounded() -> None:
    policy = RetryPolicy(max_retries=10, backoff_base_s=0.5, backoff_max_s=8.0,
                         rng=random.Random(7))
    for retry in range(10):
        ceiling = min(8.0, 0.5 * 2 ** retry)
        delays = [policy.delay(retry) for _ in range(200)]
        assert all(0.0 <= d <= ceiling for d in delays)
        assert max(delays) > 0.8 * ceiling            # the whole range is drawn from
    assert policy.delay(0, 3.0) == 3.0 and policy.delay(5, 3600.0) == MAX_RETRY_AFTER_S
    with pytest.raises(ValueError, match="max_retries"):
        RetryPolicy(max_retries=-1)


def test_connection_errors_are_retried_then_raised(sleeps: list[float]) -> None:
    refused = httpx.ConnectError("connection refused")
    handler, seen = sequence(refused)
    with mock(handler) as client, pytest.raises(APIConnectionError) as failed:
        client.replan("p1", 1, 60.0)          # never sent: safe to repeat, even a re-plan
    assert type(failed.value) is APIConnectionError
    assert isinstance(failed.value.__cause__, httpx.ConnectError)
    assert len(seen) == 4 and len(sleeps) == 3
    assert all(0.0 <= s <= min(8.0, 0.5 * 2 ** i) for i, s in enumerate(sleeps))
    handler, seen = sequence(refused, httpx.ConnectTimeout("slow"),
                             httpx.Response(202, json=ACCEPTED))
    with mock(handler) as client:
        assert client.plan(SCENARIO, wait=False).plan_id == "p1"
    assert len(seen) == 3


@pytest.mark.parametrize("call", [
    lambda c: c.replan("p1", 1, 60.0), lambda c: c.plan(SCENARIO, wait=False),
    lambda c: c.cancel("p1")])
def test_a_request_that_may_have_been_handled_is_not_repeated(
        sleeps: list[float], call: Callable[[PlannerClient], Any]) -> None:
    handler, seen = sequence(httpx.ReadTimeout("no answer"))
    with mock(handler) as client, pytest.raises(APITimeoutError):
        call(client)
    assert len(seen) == 1 and sleeps == []


def test_a_get_is_repeated_after_a_read_timeout(sleeps: list[float]) -> None:
    handler, seen = sequence(httpx.ReadTimeout("no answer"), httpx.RemoteProtocolError("hup"),
                             httpx.ReadTimeout("no answer"), httpx.ReadTimeout("again"))
    with mock(handler) as client, pytest.raises(APITimeoutError, match="after 4 attempts"):
        client.get("p1")
    assert len(seen) == 4 and len(sleeps) == 3


def test_the_async_client_retries_alike(sleeps: list[float]) -> None:
    flaky, seen = sequence(httpx.ConnectError("refused"),
                           error(503, "OVERLOADED", headers={"Retry-After": "0"}),
                           error(404, "NOT_FOUND", "plan_id"))
    silent, replans = sequence(httpx.ReadTimeout("no answer"))

    async def run(handler: Handler, call: Callable[[AsyncPlannerClient], Any]) -> None:
        http = httpx.AsyncClient(transport=httpx.MockTransport(handler))
        async with AsyncPlannerClient("http://planner.test", http_client=http) as client:
            await call(client)
        await http.aclose()

    with pytest.raises(NotFound):
        asyncio.run(run(flaky, lambda c: c.get("p1")))
    assert len(seen) == 3 and len(sleeps) == 2 and sleeps[1] == 0.0
    with pytest.raises(APITimeoutError):
        asyncio.run(run(silent, lambda c: c.replan("p1", 1, 60.0)))
    assert len(replans) == 1 and len(sleeps) == 2


def test_each_call_has_the_timeout_of_its_budget() -> None:
    timeouts: dict[str, dict[str, float]] = {}

    def handler(request: httpx.Request) -> httpx.Response:
        timeouts[f"{request.method} {request.url.path}"] = request.extensions["timeout"]
        if request.url.path == "/plan":
            return httpx.Response(202, json=ACCEPTED)
        return error(404, "NOT_FOUND")

    with mock(handler, timeout=12.0) as client:
        client.plan(SCENARIO, wait=False, wait_s=5.0)
        for call in (lambda: client.replan("p1", 1, 1.0), lambda: client.get("p1")):
            with pytest.raises(NotFound):
                call()
    assert timeouts["POST /plan"]["read"] == 15.0          # wait_s + 10 s
    assert timeouts["POST /replan"]["read"] == 30.0
    assert timeouts["GET /plans/p1"]["read"] == 12.0
    assert all(t["connect"] <= 10.0 for t in timeouts.values())


def test_a_success_body_that_is_not_the_model_is_a_validation_error() -> None:
    handler, _ = sequence(httpx.Response(200, json={"plan_id": "p1", "colour": "red"}))
    with mock(handler) as client, pytest.raises(APIResponseValidationError) as bad:
        client.get("p1")
    assert bad.value.status == 200 and isinstance(bad.value, APIError)


def test_the_url_and_key_come_from_the_environment_when_the_client_is_made(
        monkeypatch: pytest.MonkeyPatch) -> None:
    handler, seen = sequence(httpx.Response(202, json=ACCEPTED))
    http = httpx.Client(transport=httpx.MockTransport(handler))
    monkeypatch.setenv("RKSP_URL", "http://env.test:9000/rksp/")
    monkeypatch.setenv("RKSP_API_KEY", "k-env")
    from_env = PlannerClient(http_client=http)
    monkeypatch.setenv("RKSP_URL", "http://later.test")     # read at construction only
    given = PlannerClient("http://arg.test", api_key="k-arg", http_client=http)
    monkeypatch.delenv("RKSP_URL")
    monkeypatch.delenv("RKSP_API_KEY")
    bare = PlannerClient(http_client=http)
    for client in (from_env, given, bare):
        client.plan(SCENARIO, wait=False)
    assert [str(r.url) for r in seen] == ["http://env.test:9000/rksp/plan",
                                          "http://arg.test/plan", "http://127.0.0.1:8000/plan"]
    assert [r.headers.get("authorization") for r in seen] == ["Bearer k-env", "Bearer k-arg",
                                                               None]
    assert "k-env" not in repr(from_env) and from_env.base_url == "http://env.test:9000/rksp"
    with pytest.raises(ValueError, match="http"):
        PlannerClient("planner.test:8000")
