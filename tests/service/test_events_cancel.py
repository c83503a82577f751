"""Progress as server-sent events, and cancelling a plan in work, over HTTP."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from rksp.planner.core.scenario import builtin_scenario
from tests.service.live import Server


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    running = Server(tmp_path_factory.mktemp("rksp-events"))
    running.start()
    yield running
    running.stop()


def _events(server: Server, plan_id: str, last_id: int | None = None,
            ids: list[int] | None = None) -> list[dict[str, Any]]:
    events: list[dict[str, Any]] = []
    headers = {} if last_id is None else {"Last-Event-ID": str(last_id)}
    with httpx.stream("GET", f"{server.url}/plans/{plan_id}/events", timeout=120.0,
                      headers=headers) as reply:
        assert reply.status_code == 200
        assert reply.headers["content-type"].startswith("text/event-stream")
        name = None
        for line in reply.iter_lines():
            if line.startswith("id: ") and ids is not None:
                ids.append(int(line[4:]))
            elif line.startswith("event: "):
                name = line[7:]
            elif line.startswith("data: "):
                event = json.loads(line[6:])
                assert event["event"] == name
                events.append(event)
    return events


def test_the_events_stream_the_tree_then_the_first_path_then_the_refinement(
        server: Server) -> None:
    # the maze: RKP grows for seconds (narrow-passage's tree can reach the goal within
    # the 0.5 s between two progress reports)
    body = {**builtin_scenario("maze-like"),
            "options": {"seed": 0, "wait_s": 0.0, "time_budget_s": 15.0}}
    accepted = httpx.post(f"{server.url}/plan", json=body, timeout=30.0)
    assert accepted.status_code == 202, accepted.text
    events = _events(server, accepted.json()["plan_id"])
    names = [e["event"] for e in events]
    assert names[-1] == "done" and names.count("done") == 1
    assert "progress" in names and "first_path" in names
    assert names.index("progress") < names.index("first_path")
    growth = [e for e in events if e["event"] == "progress"]
    assert all(e["vertices"] >= 1 and e["budget_s"] == 15.0 for e in growth)
    assert [e["iterations"] for e in growth] == sorted(e["iterations"] for e in growth)
    assert events[-1]["status"] == "EXACT"
    # a finished plan's stream replays its history; Last-Event-ID resumes after an event
    ids: list[int] = []
    again = _events(server, accepted.json()["plan_id"], ids=ids)
    assert again == events and ids == list(range(len(events)))
    resumed = _events(server, accepted.json()["plan_id"], last_id=len(events) - 3)
    assert resumed == events[-2:]


def test_a_cancelled_plan_stops_and_says_so(server: Server) -> None:
    body = {**builtin_scenario("maze-like"),
            "options": {"seed": 0, "wait_s": 0.0, "time_budget_s": 120.0}}
    accepted = httpx.post(f"{server.url}/plan", json=body, timeout=30.0)
    plan_id = accepted.json()["plan_id"]
    time.sleep(1.0)
    started = time.monotonic()
    cancelled = httpx.delete(f"{server.url}/plans/{plan_id}", timeout=30.0)
    assert cancelled.status_code == 202, cancelled.text
    events = _events(server, plan_id)
    assert events[-1] == {"event": "done", "status": "CANCELLED", "version": events[-1]["version"]}
    assert time.monotonic() - started < 10.0     # the worker stopped, not the 120 s budget
    plan = httpx.get(f"{server.url}/plans/{plan_id}", timeout=30.0)
    assert plan.status_code == 200 and plan.json()["status"] == "CANCELLED"
    # a finished plan's DELETE removes the session
    assert httpx.delete(f"{server.url}/plans/{plan_id}").status_code == 204
    assert httpx.get(f"{server.url}/plans/{plan_id}").status_code == 404
