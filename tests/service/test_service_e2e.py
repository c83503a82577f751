"""End to end over HTTP: a real uvicorn server on loopback, the embedded store and pool.

Plan open-water, fetch it, re-plan with a sphere dropped on the path, get a new
version that avoids it; a stale version is 409; malformed input 422 naming the
field; unknown plans 404; a restarted server still has the plan.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import httpx
import numpy as np
import pytest

from rksp.planner.core.scenario import builtin_scenario
from tests.service.live import Server


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    running = Server(tmp_path_factory.mktemp("rksp-data"))
    running.start()
    yield running
    running.stop()


@pytest.fixture(scope="module")
def planned(server: Server) -> dict[str, Any]:
    body = {**builtin_scenario("open-water"), "options": {"seed": 1, "wait_s": 120.0}}
    response = httpx.post(f"{server.url}/plan", json=body, timeout=150.0)
    assert response.status_code == 200, response.text
    assert response.headers["X-Plan-State"] == "done"
    return dict(response.json())


def test_a_plan_over_http_is_exact_refined_and_versioned(server: Server,
                                                         planned: dict[str, Any]) -> None:
    assert planned["status"] == "EXACT"
    assert planned["version"] == 2 and planned["refinement"] == "REFINED"
    assert planned["stats"]["flyability"]["passed"] is True
    first = httpx.get(f"{server.url}/plans/{planned['plan_id']}", params={"version": 1})
    assert first.status_code == 200
    assert first.json()["refinement"] == "NOT_REQUESTED"   # the first path, kept
    latest = httpx.get(f"{server.url}/plans/{planned['plan_id']}", timeout=30.0).json()
    assert latest["version"] == 2
    assert len(latest["trajectory"]) == len(planned["trajectory"])


def test_a_replan_around_a_dropped_sphere_gives_a_new_version_that_avoids_it(
        server: Server, planned: dict[str, Any]) -> None:
    samples = planned["trajectory"]
    k = int(np.searchsorted([s["t"] for s in samples], 150.0))
    sphere = {"id": "drop", "type": "sphere", "center": samples[k]["position"], "radius": 10.0}
    body = {"plan_id": planned["plan_id"], "version": planned["version"], "t": 60.0,
            "add": [sphere]}
    response = httpx.post(f"{server.url}/replan", json=body, timeout=60.0)
    assert response.status_code == 200, response.text
    answer = response.json()
    assert answer["status"] == "REPLANNED" and answer["version"] == planned["version"] + 1
    # where the call's time went: the queue, the re-planning process, the way back
    timing = dict(part.split(";dur=") for part in response.headers["Server-Timing"].split(", "))
    assert set(timing) == {"queue", "replan", "handback"}
    assert all(float(ms) >= 0.0 for ms in timing.values())
    assert float(timing["replan"]) >= answer["stats"]["latency_ms"] - 1.0
    # the changed part: from the last sample at or before the call's time on
    section = answer["section"]
    assert section and section[0]["t"] <= 60.0 < section[1]["t"]
    assert answer["section_from_t"] == section[0]["t"]
    latest = httpx.get(f"{server.url}/plans/{planned['plan_id']}", timeout=30.0).json()
    assert latest["version"] == answer["version"]
    positions = np.array([s["position"] for s in latest["trajectory"]])
    gap = np.linalg.norm(positions - np.asarray(sphere["center"]), axis=1).min()
    assert gap >= 10.0, gap
    # the version it referred to is stale now
    stale = httpx.post(f"{server.url}/replan", json=body, timeout=60.0)
    assert stale.status_code == 409
    assert stale.json()["error"]["code"] == "VERSION_CONFLICT"
    assert stale.json()["error"]["field"] == "version"
    # answered before NPO refined the new section: the refined plan follows as a version
    assert answer["refinement_follows"] is True
    in_flight = _refinements_until_stored(server, planned["plan_id"], answer["version"])
    assert max(in_flight) >= 1 and in_flight[-1] == 0, in_flight
    refined = _next_version(server, planned["plan_id"], answer["version"])
    assert refined["stats"]["replan"]["refines_version"] == answer["version"]
    assert refined["stats"]["replan"]["refinement"]["status"] == "REFINED"
    positions = np.array([s["position"] for s in refined["trajectory"]])
    assert np.linalg.norm(positions - np.asarray(sphere["center"]), axis=1).min() >= 10.0
    # a vehicle that re-plans the repaired version before taking up the refinement is
    # answered (the server's refinement gives way); its repair is stored after it
    k = int(np.searchsorted([s["t"] for s in section], 170.0))
    second = {"id": "drop2", "type": "sphere", "center": section[k]["position"],
              "radius": 8.0}
    again = httpx.post(f"{server.url}/replan", timeout=60.0, json={
        "plan_id": planned["plan_id"], "version": answer["version"], "t": 75.0,
        "add": [second]})
    assert again.status_code == 200, again.text
    assert again.json()["version"] == refined["version"] + 1


def _refinements_until_stored(server: Server, plan_id: str, version: int) -> list[int]:
    """``rksp_refinements_in_flight`` read every 20 ms until the plan has a version after
    ``version`` and the gauge is back to 0 (within a minute)."""
    seen: list[int] = []
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        text = httpx.get(f"{server.url}/metrics", timeout=30.0).text
        line = next(x for x in text.splitlines() if x.startswith("rksp_refinements_in_flight "))
        seen.append(int(float(line.split()[1])))
        latest = httpx.get(f"{server.url}/plans/{plan_id}", timeout=30.0).json()
        if latest["version"] > version and seen[-1] == 0:
            return seen
        time.sleep(0.02)
    raise AssertionError(f"the refinement of {version} did not end within 60 s: {seen[-5:]}")


def _next_version(server: Server, plan_id: str, version: int) -> dict[str, Any]:
    """The plan once it has a version after ``version`` (within a minute)."""
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        latest = httpx.get(f"{server.url}/plans/{plan_id}", timeout=30.0).json()
        if latest["version"] > version:
            return dict(latest)
        time.sleep(0.2)
    raise AssertionError(f"no version after {version} within 60 s")


def test_a_replan_from_a_measured_state_starts_where_the_vehicle_is(
        server: Server, planned: dict[str, Any]) -> None:
    latest = httpx.get(f"{server.url}/plans/{planned['plan_id']}", timeout=30.0).json()
    samples = latest["trajectory"]
    k = int(np.searchsorted([s["t"] for s in samples], 30.0, side="right")) - 1
    state = {key: list(samples[k][key]) for key in ("position", "attitude", "velocity",
                                                     "rates")}
    state["position"][1] += 5.0                       # five metres east of its plan
    body = {"plan_id": planned["plan_id"], "version": latest["version"], "t": 30.0,
            "state": state}
    response = httpx.post(f"{server.url}/replan", json=body, timeout=60.0)
    assert response.status_code == 200, response.text
    answer = response.json()
    assert answer["status"] == "REPLANNED", answer["stats"]
    assert answer["method"] == "track_back_from_measured_state"
    assert answer["refinement_follows"] is False       # no new section to refine
    assert answer["section"][0]["position"] == pytest.approx(state["position"])


@pytest.mark.parametrize(("mutate", "field"), [
    (lambda b: b["goal"].update(radius=-2.0), "goal.radius"),
    (lambda b: b["bounds"].update(min=[0.0, 0.0]), "bounds.min"),
    (lambda b: b.update(colour="red"), "colour"),
    (lambda b: b["start"].update(position=[1.0, "x", 3.0]), "start.position.1"),
])
def test_malformed_plans_are_422_naming_the_field(server: Server, mutate: Any,
                                                  field: str) -> None:
    body = builtin_scenario("open-water")
    mutate(body)
    response = httpx.post(f"{server.url}/plan", json=body, timeout=30.0)
    assert response.status_code == 422, response.text
    error = response.json()["error"]
    assert error["code"] == "INVALID_REQUEST" and error["field"] == field
    assert error["request_id"] == response.headers["X-Request-ID"]


def test_unknown_plans_are_404(server: Server) -> None:
    response = httpx.get(f"{server.url}/plans/nope")
    assert response.status_code == 404
    assert response.json()["error"]["code"] == "NOT_FOUND"


def test_a_plan_that_cannot_start_is_a_status_in_a_200(server: Server) -> None:
    body = builtin_scenario("open-water")
    body["start"]["position"] = body["obstacles"][0]["center"]
    body["options"] = {"wait_s": 60.0}
    response = httpx.post(f"{server.url}/plan", json=body, timeout=90.0)
    assert response.status_code == 200, response.text
    assert response.json()["status"] == "INVALID_START"
    assert response.json()["trajectory"] == []


def test_metrics_count_requests_plans_and_replans(server: Server,
                                                  planned: dict[str, Any]) -> None:
    text = httpx.get(f"{server.url}/metrics").text
    assert 'rksp_request_seconds_count{code="200",method="POST",route="/plan"}' in text
    assert 'rksp_plans_total{status="EXACT"}' in text
    assert "rksp_queue_depth 0.0" in text
    assert "rksp_refinements_in_flight " in text
    assert 'rksp_worker_warm_up_seconds{worker="0"}' in text


def test_the_plan_survives_a_restart(server: Server, planned: dict[str, Any]) -> None:
    server.stop()
    server.start()
    response = httpx.get(f"{server.url}/plans/{planned['plan_id']}", params={"version": 2},
                         timeout=30.0)
    assert response.status_code == 200
    assert response.json()["trajectory"] == planned["trajectory"]
