"""Under load, over HTTP: a real server with one worker and a queue of 4 refuses the
excess with 503 ``OVERLOADED`` and ``Retry-After``, never 500, loses no accepted
plan, and accepts a refused client that retries after ``Retry-After``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from rksp.planner.core.scenario import builtin_scenario
from rksp_client.types import PLAN_STATUSES
from tests.service.live import Server

QUEUE_LIMIT = 4
#: the bursts tried until one has both answers: (scenario, concurrent clients)
BURSTS = (("open-water", 16), ("open-water", 48), ("maze-like", 16))
#: s, the plans' budget (the 503's Retry-After is derived from it: keep it short)
BUDGET_S = 2.0


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    # live.Server runs RKSP_WORKERS=1 itself
    running = Server(tmp_path_factory.mktemp("rksp-data"),
                     {"RKSP_QUEUE_LIMIT": str(QUEUE_LIMIT)})
    running.start()
    yield running
    running.stop()


def _body(name: str) -> dict[str, Any]:
    return {**builtin_scenario(name),
            "options": {"wait_s": 0, "refine": False, "time_budget_s": BUDGET_S}}


def _burst(url: str, body: dict[str, Any], clients: int) -> list[httpx.Response]:
    """``clients`` threads POST /plan at once; their responses."""
    barrier = threading.Barrier(clients)
    answers: list[httpx.Response | BaseException | None] = [None] * clients

    def post(i: int) -> None:
        with httpx.Client(timeout=60.0) as client:
            barrier.wait()
            try:
                answers[i] = client.post(f"{url}/plan", json=body)
            except httpx.HTTPError as err:
                answers[i] = err

    threads = [threading.Thread(target=post, args=(i,)) for i in range(clients)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    failed = [a for a in answers if not isinstance(a, httpx.Response)]
    assert not failed, f"requests without an answer: {failed[:3]}"
    return [a for a in answers if isinstance(a, httpx.Response)]


def _overloaded(response: httpx.Response) -> int:
    """Check a 503's body and header; its Retry-After (s)."""
    error = response.json()["error"]
    assert error["code"] == "OVERLOADED", error
    assert error["message"]
    assert error["request_id"] == response.headers["X-Request-ID"]
    retry_after = response.headers.get("Retry-After")
    assert retry_after is not None and retry_after.isdigit(), response.headers
    assert int(retry_after) >= 1
    return int(retry_after)


def _fetch_done(client: httpx.Client, url: str, plan_id: str, within_s: float
                ) -> dict[str, Any]:
    """GET the plan until ``X-Plan-State: done``; its body."""
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        response = client.get(f"{url}/plans/{plan_id}")
        assert response.status_code in (200, 202), (plan_id, response.status_code,
                                                    response.text[:300])
        if response.status_code == 200 and response.headers["X-Plan-State"] == "done":
            return dict(response.json())
        time.sleep(0.1)
    raise AssertionError(f"plan {plan_id} not done within {within_s} s")


def test_a_full_queue_is_503_with_retry_after_and_no_accepted_plan_is_lost(
        server: Server) -> None:
    started = time.monotonic()
    for name, clients in BURSTS:
        body = _body(name)
        responses = _burst(server.url, body, clients)
        codes = [r.status_code for r in responses]
        assert set(codes) <= {202, 503}, codes        # no 500, no 200 with wait_s 0
        if 202 in codes and 503 in codes:
            break
        # the server kept up with every request (no 503): wait for them, then more load
        with httpx.Client(timeout=30.0) as client:
            for r in responses:
                if r.status_code == 202:
                    _fetch_done(client, server.url, r.json()["plan_id"], 60.0)
    else:
        pytest.fail(f"no burst gave both 202 and 503: {BURSTS}")
    accepted = [r for r in responses if r.status_code == 202]
    refused = [r for r in responses if r.status_code == 503]
    assert len(accepted) >= 1 and len(refused) >= 1
    retry_after = [_overloaded(r) for r in refused]
    for r in accepted:
        assert r.headers["Location"] == f"/plans/{r.json()['plan_id']}"
        assert r.headers["Retry-After"].isdigit()
    assert len({r.json()["plan_id"] for r in accepted}) == len(accepted)

    with httpx.Client(timeout=30.0) as client:
        # every accepted plan comes to an end with a status: none is lost
        for r in accepted:
            plan = _fetch_done(client, server.url, r.json()["plan_id"], 60.0)
            assert plan["plan_id"] == r.json()["plan_id"]
            assert plan["status"] in PLAN_STATUSES, plan["status"]
            assert plan["status"] == "EXACT", plan["message"]
            assert plan["refinement"] == "NOT_REQUESTED" and plan["trajectory"]

        # a refused client that waits Retry-After and tries again gets in
        wait_s = retry_after[0]
        deadline = time.monotonic() + 45.0
        while True:
            time.sleep(wait_s)
            again = client.post(f"{server.url}/plan", json=body)
            assert again.status_code in (202, 503), again.text[:300]
            if again.status_code == 202:
                break
            wait_s = _overloaded(again)
            assert time.monotonic() < deadline, "still refused after 45 s of retries"
        plan = _fetch_done(client, server.url, again.json()["plan_id"], 60.0)
        assert plan["status"] == "EXACT"
    print(f"{len(accepted)} accepted, {len(refused)} refused ({name}, {clients} clients);"
          f" {time.monotonic() - started:.1f} s")
