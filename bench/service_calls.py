"""The REST service bench's calls: their record, percentiles, POST /plan, concurrent
clients, and the table rows (:mod:`bench.service`)."""

from __future__ import annotations

import contextlib
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import httpx
import numpy as np

from rksp.planner.core.scenario import builtin_scenario

#: s, how long a POST /plan may hold (the wire's largest wait)
WAIT_S = 300.0
#: goals: HTTP overhead on maze-like; /replan p95 with 4 vehicles


@dataclass
class Calls:
    """Latencies (s) of a series of calls, its wall time (s), and what came back."""

    latencies: list[float] = field(default_factory=list)
    wall_s: float = 0.0
    outcomes: dict[str, int] = field(default_factory=dict)
    accepted_202: int = 0
    #: s, the planner's own time of each call (the plan's ``timings.total_s``, the
    #: re-plan's ``latency_ms``), and the answers' sizes (bytes)
    inner: list[float] = field(default_factory=list)
    sizes: list[int] = field(default_factory=list)
    #: one record per answered re-plan (round, vehicle, latency, the answer's figures)
    records: list[dict[str, Any]] = field(default_factory=list)

    def extra(self) -> list[float]:
        """s, each call's latency beyond the planner's own time."""
        return [a - b for a, b in zip(self.latencies, self.inner, strict=True)]

    def count(self, outcome: str) -> None:
        self.outcomes[outcome] = self.outcomes.get(outcome, 0) + 1


def pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def plan_body(name: str, seed: int, budget_s: float) -> dict[str, Any]:
    return {**builtin_scenario(name),
            "options": {"seed": seed, "time_budget_s": budget_s, "refine": True,
                        "wait_s": WAIT_S}}


def post_plan(client: httpx.Client, url: str, body: dict[str, Any],
               calls: Calls | None = None) -> tuple[float, dict[str, Any], bool]:
    """POST /plan to its end: the latency (s), the plan, and whether it came as a 202
    (then fetched until done); counted in ``calls`` when given."""
    started = time.perf_counter()
    response = client.post(f"{url}/plan", json=body)
    late = response.status_code == 202
    if late:
        location = f"{url}{response.headers['Location']}"
        while True:
            time.sleep(0.05)
            response = client.get(location)
            if response.status_code == 200 and response.headers["X-Plan-State"] == "done":
                break
    if response.status_code != 200:
        raise SystemExit(f"POST /plan: {response.status_code} {response.text[:500]}")
    latency = time.perf_counter() - started
    answer = dict(response.json())
    if calls is not None:
        with _COUNT:
            calls.latencies.append(latency)
            calls.inner.append(float(answer["stats"]["timings"]["total_s"]))
            calls.sizes.append(len(response.content))
            calls.count(f"{answer['status']}/{answer['refinement']}")
            calls.accepted_202 += late
    return latency, answer, late


_COUNT = threading.Lock()


def concurrent(clients: int, work: Callable[[int, httpx.Client, threading.Barrier], None]
                ) -> float:
    """Run ``work(i, client, barrier)`` in ``clients`` threads started together; the
    wall time (s) from the start to the last one's end."""
    barrier = threading.Barrier(clients + 1)
    errors: list[BaseException] = []

    def run(i: int) -> None:
        try:
            with httpx.Client(timeout=WAIT_S + 60.0) as client:
                work(i, client, barrier)
        except BaseException as err:  # reported by the main thread
            errors.append(err)
            barrier.abort()

    threads = [threading.Thread(target=run, args=(i,)) for i in range(clients)]
    for thread in threads:
        thread.start()
    with contextlib.suppress(threading.BrokenBarrierError):
        barrier.wait()
    started = time.perf_counter()
    for thread in threads:
        thread.join()
    if errors:
        raise errors[0]
    return time.perf_counter() - started


def row(label: str, calls: Calls, n_clients: int) -> str:
    lat = calls.latencies
    rate = len(lat) / calls.wall_s if calls.wall_s > 0 else float("nan")
    outcomes = ", ".join(f"{k} {v}" for k, v in sorted(calls.outcomes.items()))
    late = f"; {calls.accepted_202} via 202" if calls.accepted_202 else ""
    size = f"{np.median(calls.sizes) / 1000:7.0f}" if calls.sizes else f"{'-':>7}"
    return (f"{label:30} {n_clients:>7} {len(lat):>4} {pct(lat, 50):8.3f} {pct(lat, 95):8.3f}"
            f" {pct(lat, 99):8.3f} {rate:7.3f} {pct(calls.inner, 50):8.3f}"
            f" {pct(calls.extra(), 50):8.3f} {size}  {outcomes}{late}")


HEADER = (f"{'what':30} {'clients':>7} {'n':>4} {'p50 s':>8} {'p95 s':>8} {'p99 s':>8}"
          f" {'per s':>7} {'inner s':>8} {'extra s':>8} {'kB':>7}  outcomes")


LEGEND = ("per s: calls/s over the series' wall time; inner s: median of the planner's own"
          " time (the plan's stats.timings.total_s, the re-plan's stats.latency_ms); extra s:"
          " median of latency - inner (HTTP, JSON, store, process hand-over, queueing);"
          " kB: median answer size")


def load_average() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f}"
