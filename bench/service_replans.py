"""The REST service bench's /replan part (:mod:`bench.service`): vehicles re-planning
around fresh spheres in rounds, on a drained server, with where each call's time goes
(the answers' ``Server-Timing``)."""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from bench.service_calls import Calls, concurrent, pct, plan_body, post_plan

#: the goal: /replan p95 with 4 vehicles re-planning at once (s)
REPLAN_P95_GOAL_S = 0.100
#: the re-plan pattern: first call at t (s), the sphere's lead ahead of t (s), the step
REPLAN_T0_S, REPLAN_LEAD_S, REPLAN_STEP_S, SPHERE_RADIUS_M = 60.0, 90.0, 15.0, 10.0


def _sample_at(samples: list[dict[str, Any]], t: float) -> dict[str, Any]:
    times = np.array([s["t"] for s in samples])
    return samples[min(int(np.searchsorted(times, t)), len(samples) - 1)]


@dataclass
class Vehicle:
    """A vehicle's session: its plan, latest version, and the samples it flies."""

    plan_id: str
    version: int
    samples: list[dict[str, Any]]


def _replans(url: str, vehicles: list[Vehicle], rounds: int, tag: str
             ) -> tuple[Calls, list[float]]:
    """``rounds`` rounds in which every vehicle re-plans at once around a fresh sphere
    ahead on its plan: the calls, and each session's first call's latency."""
    calls = Calls()
    firsts: list[float] = []
    lock = threading.Lock()
    step = threading.Barrier(len(vehicles))

    def work(i: int, client: httpx.Client, barrier: threading.Barrier) -> None:
        try:
            rounds_of(vehicles[i], i, client, barrier)
        except BaseException:
            step.abort()                      # the others do not wait for this one
            raise

    def rounds_of(vehicle: Vehicle, i: int, client: httpx.Client,
                  barrier: threading.Barrier) -> None:
        barrier.wait()
        for k in range(rounds):
            t = REPLAN_T0_S + REPLAN_STEP_S * k
            centre = _sample_at(vehicle.samples, t + REPLAN_LEAD_S)["position"]
            sphere = {"id": f"{tag}-{i}-{k}", "type": "sphere", "center": centre,
                      "radius": SPHERE_RADIUS_M}
            _follow_latest(client, url, vehicle)
            body = {"plan_id": vehicle.plan_id, "version": vehicle.version, "t": t,
                    "add": [sphere]}
            step.wait()                       # the vehicles' calls of a round go together
            started = time.perf_counter()
            response = client.post(f"{url}/replan", json=body)
            latency = time.perf_counter() - started
            # the answer is read once every vehicle of the round has its own: the vehicles
            # share this machine's two cores with the server, and decoding 1.5 MB of JSON
            # (~15 ms) would otherwise take CPU from the calls still in the server
            step.wait()
            if response.status_code != 200:
                with lock:
                    calls.count(f"HTTP {response.status_code}")
                continue
            answer = response.json()
            with lock:
                calls.latencies.append(latency)
                calls.inner.append(float(answer["stats"].get("latency_ms", 0.0)) / 1000.0)
                calls.sizes.append(len(response.content))
                calls.count(answer["status"])
                calls.records.append({
                    "tag": tag, "round": k, "vehicle": i, "latency_ms": 1000.0 * latency,
                    "status": answer["status"], "method": answer["method"],
                    "lrk_ms": answer["stats"].get("latency_ms"),
                    "worker_ms": answer["stats"].get("worker_ms"),
                    **_server_timing(response.headers.get("Server-Timing", "")),
                    "bytes": len(response.content)})
                if k == 0:
                    firsts.append(latency)
            if answer["status"] != "STILL_VALID" and answer["section"]:
                # the new plan from the re-plan time on (all the vehicle flies from here)
                vehicle.version = answer["version"]
                vehicle.samples = answer["section"]

    calls.wall_s = concurrent(len(vehicles), work)
    return calls, firsts


def _server_timing(header: str) -> dict[str, float]:
    """The parts of a ``Server-Timing`` header, as ``{name}_ms``."""
    parts = {}
    for item in filter(None, (part.strip() for part in header.split(","))):
        name, _, duration = item.partition(";dur=")
        parts[f"{name}_ms"] = float(duration)
    return parts


def _follow_latest(client: httpx.Client, url: str, vehicle: Vehicle) -> None:
    """Take up the plan's latest version (a re-plan's refinement follows its answer as
    the next version), as a vehicle does between re-plans; not timed."""
    latest = client.get(f"{url}/plans/{vehicle.plan_id}").json()
    if latest["version"] > vehicle.version:
        vehicle.version, vehicle.samples = latest["version"], latest["trajectory"]


def _vehicles(url: str, n: int, seed: int, budget_s: float) -> list[Vehicle]:
    """``n`` vehicles, each with its own open-water plan (seeds ``seed``, ``seed`` + 1,
    ...: a fleet's vehicles fly their own plans, and obstacles dropped on the same plan
    would make one bad round count once per vehicle), planned concurrently."""
    out: list[Vehicle | None] = [None] * n

    def work(i: int, client: httpx.Client, barrier: threading.Barrier) -> None:
        barrier.wait()
        _, answer, _ = post_plan(client, url, plan_body("open-water", seed + i, budget_s))
        if answer["status"] != "EXACT":
            raise SystemExit(f"open-water plan for a vehicle: {answer['status']}")
        out[i] = Vehicle(answer["plan_id"], answer["version"], answer["trajectory"])

    concurrent(n, work)
    return [v for v in out if v is not None]


def _gauge(text: str, name: str) -> float:
    line = next(x for x in text.splitlines() if x.startswith(f"{name} "))
    return float(line.split()[1])


def _drained(url: str, limit_s: float = 120.0) -> None:
    """Wait until the server has no plan and no re-plan refinement left to do (those of
    the phase before: each re-plan phase starts on an idle server), up to ``limit_s``."""
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        text = httpx.get(f"{url}/metrics", timeout=30.0).text
        if not _gauge(text, "rksp_queue_depth") and not _gauge(text,
                                                               "rksp_refinements_in_flight"):
            return
        time.sleep(0.2)
    raise SystemExit(f"the server still had work {limit_s:g} s after the phase before")


def replan_phase(url: str, rounds: int, seed: int, budget: float, dump: Path | None
                  ) -> tuple[Calls, list[float], Calls, list[float]]:
    """The /replan part: 1 vehicle, then 4 at once (their plans first); each call's
    figures written to ``dump`` when given."""
    vehicles = _vehicles(url, 5, seed, budget)
    _drained(url)
    one, one_first = _replans(url, vehicles[:1], rounds, "one")
    _drained(url)
    four, four_first = _replans(url, vehicles[1:], rounds, "four")
    if dump is not None:
        dump.write_text(json.dumps(one.records + four.records, indent=1))
    return one, one_first, four, four_first


def replan_summary(one: Calls, one_first: list[float], four: Calls,
                    four_first: list[float]) -> None:
    p95 = pct(four.latencies, 95)
    print(f"/replan p95 with 4 vehicles at once: {1000 * p95:.0f} ms; goal <"
          f" {1000 * REPLAN_P95_GOAL_S:.0f} ms: "
          + ("met" if p95 < REPLAN_P95_GOAL_S else "NOT met"))
    others = sum(v for calls in (one, four) for k, v in calls.outcomes.items()
                 if k != "REPLANNED")
    later = _without_firsts(four, four_first)
    print(f"  re-plans not REPLANNED: {others} of {len(one.latencies) + len(four.latencies)};"
          f" each session's first call: 1 vehicle {1000 * one_first[0]:.0f} ms,"
          f" 4 vehicles median {1000 * np.median(four_first):.0f} ms; later calls at 4"
          f" vehicles p50 {1000 * pct(later, 50):.0f} ms, p95 {1000 * pct(later, 95):.0f} ms;"
          f" 1 vehicle, latency beyond the re-planner's own time: median"
          f" {1000 * pct(one.extra(), 50):.0f} ms")
    for label, calls in (("1 vehicle", one), ("4 vehicles", four)):
        print(f"  where a call's time goes, {label} (median / p95 ms): {_parts(calls)}")


def _parts(calls: Calls) -> str:
    """The medians and p95 of the server's ``Server-Timing`` parts of re-plan calls, of
    LRK's own time within the re-planning process, and of what is left of the latency
    (HTTP both ways, the request's validation, the client)."""
    rows = [r for r in calls.records if "replan_ms" in r]
    if not rows:
        return "no Server-Timing"
    server = ("queue_ms", "replan_ms", "handback_ms")
    columns = {"queue": [r["queue_ms"] for r in rows],
               "replan": [r["replan_ms"] for r in rows],
               "of which LRK": [r["lrk_ms"] for r in rows],
               "handback": [r["handback_ms"] for r in rows],
               "HTTP and client": [r["latency_ms"] - sum(r[k] for k in server) for r in rows]}
    return "; ".join(f"{name} {pct(v, 50):.1f} / {pct(v, 95):.1f}"
                     for name, v in columns.items())


def _without_firsts(calls: Calls, firsts: list[float]) -> list[float]:
    """The latencies without each session's first call."""
    rest = list(calls.latencies)
    for value in firsts:
        rest.remove(value)
    return rest
