"""The REST service end to end: /plan and /replan latency, HTTP overhead, cold vs warm.

Run: ``.venv/bin/python -m bench.service`` (``--quick``: no maze-like and no
16 clients, fewer plans and re-plans; ``--plans N`` plans at 1 client,
``--rounds N`` re-plans per vehicle, ``--seed``, ``--time-budget``;
``--replan-only``: only the /replan part; ``--replan-workers N``: the server's
re-planning processes; ``--dump FILE``: every answered
re-plan's round, vehicle, latency, outcome, method and the server's own times,
as JSON).

Starts one real ``rksp serve`` in a subprocess (its own temporary data
directory, ``RKSP_WORKERS=2``, a queue limit above the run's concurrency) and
prints, all from this one run:

- cold vs warm: the time from the process start to ``/readyz`` 200 (and the
  workers' own warm-up), the first, second and later ``/plan`` latency;
- ``/plan`` latency p50/p95/p99 end to end (a POST whose ``wait_s`` covers the
  whole plan, timed to its 200) and throughput (plans/s) under 1, 4 and 16
  concurrent clients (threads, one httpx client each) on ``open-water`` with
  refinement, the same plan in this process (``rksp.planner.pipeline.plan``,
  same scenario and seed; interleaved with the 1-client calls so drift hits
  both alike) and the overhead ratio HTTP / in-process (medians); the same at 1
  client on ``maze-like``, after one uncounted maze-like plan in each planning
  worker and one in this process (each process builds the solver of a node count
  on its first plan of it);
- ``/replan`` latency p50/p95/p99 to the repaired plan with 1 and 4 vehicles
  re-planning at once (each its own open-water plan, seeds ``--seed`` + 0..4; per
  round a fresh sphere, radius 10 m, centred on the current plan's sample 90 s ahead
  of the re-plan
  time, which advances 15 s a round from t=60 s; rounds start together; before
  a round each vehicle takes up its plan's latest version, which the
  refinement of its last re-plan may have stored; each reads its answer once every
  vehicle's call of the round is answered: on this one machine a client's decoding
  would take CPU from the calls still in the server), with the answers that were
  not ``REPLANNED`` counted; each phase starts once the server has no plan and no
  re-plan refinement left (``rksp_queue_depth`` and ``rksp_refinements_in_flight`` 0:
  the phase before left up to a dozen refinements, which slowed the next phase's first
  rounds); and where a call's time goes, from the answers' ``Server-Timing``.

Goals (issue 12): HTTP overhead < 5 % of the /plan time on maze-like;
/replan p95 < 100 ms end to end with 4 vehicles re-planning at once.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from rksp.planner.core.deadline import Deadline
from rksp.planner.core.outcome import Rejection
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.scenario import builtin_scenario
from rksp.planner.pipeline import plan
from rksp.planner.rkp.planner import RKPSettings
from rksp.service.convert import problem_of
from rksp.service.launch import ServerProcess as Server
from rksp.service.settings import Settings
from rksp_client.types import PlanRequest

ROOT = Path(__file__).resolve().parents[1]
#: s, how long a POST /plan may hold (the wire's largest wait)
WAIT_S = 300.0
#: goals: HTTP overhead on maze-like; /replan p95 with 4 vehicles
OVERHEAD_GOAL, REPLAN_P95_GOAL_S = 0.05, 0.100
#: the re-plan pattern: first call at t (s), the sphere's lead ahead of t (s), the step
REPLAN_T0_S, REPLAN_LEAD_S, REPLAN_STEP_S, SPHERE_RADIUS_M = 60.0, 90.0, 15.0, 10.0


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


def _pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def _plan_body(name: str, seed: int, budget_s: float) -> dict[str, Any]:
    return {**builtin_scenario(name),
            "options": {"seed": seed, "time_budget_s": budget_s, "refine": True,
                        "wait_s": WAIT_S}}


def _post_plan(client: httpx.Client, url: str, body: dict[str, Any],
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


def _concurrent(clients: int, work: Callable[[int, httpx.Client, threading.Barrier], None]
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


def _plans(url: str, body: dict[str, Any], clients: int, per_client: int) -> Calls:
    """``clients`` concurrent clients, each planning ``per_client`` times in a row."""
    calls = Calls()

    def work(_: int, client: httpx.Client, barrier: threading.Barrier) -> None:
        barrier.wait()
        for _ in range(per_client):
            _post_plan(client, url, body, calls)

    calls.wall_s = _concurrent(clients, work)
    return calls


def _problem(body: dict[str, Any]) -> PlanningProblem:
    problem = problem_of(PlanRequest.model_validate(body))
    if isinstance(problem, Rejection):
        raise SystemExit(problem.message)
    return problem


def _in_process(problem: PlanningProblem, seed: int, budget_s: float) -> tuple[float, str]:
    """The service's work in this process (as the worker runs it): seconds, outcome."""
    started = time.perf_counter()
    result = plan(problem, RKPSettings(seed=seed), Deadline.after(budget_s), refine=True)
    return time.perf_counter() - started, f"{result.status.value}/{result.refinement.value}"


def _interleaved(url: str, name: str, seed: int, budget_s: float, n: int
                 ) -> tuple[Calls, Calls]:
    """``n`` times: one /plan at 1 client, then the same plan in this process."""
    body = _plan_body(name, seed, budget_s)
    problem = _problem(body)
    http, local = Calls(), Calls()
    started = time.perf_counter()
    with httpx.Client(timeout=WAIT_S + 60.0) as client:
        for _ in range(n):
            _post_plan(client, url, body, http)
            seconds, outcome = _in_process(problem, seed, budget_s)
            local.latencies.append(seconds)
            local.inner.append(seconds)
            local.count(outcome)
    http.wall_s = local.wall_s = time.perf_counter() - started
    http.wall_s -= sum(local.latencies)
    local.wall_s -= sum(http.latencies)
    return http, local


def _warm_maze(url: str, seed: int, budget_s: float) -> tuple[Calls, float]:
    """The first maze-like plans, not counted: one in each of the server's two planning
    workers at once, and one in this process.  A process builds the NPO solver of a node
    count it has not met on its first plan of that count (~1.5 s for maze-like's 384
    intervals): without this, two of the three counted HTTP plans would each pay a
    build (one per worker) against one of the three in-process plans, and the
    overhead would measure that rather than the service."""
    body = _plan_body("maze-like", seed, budget_s)
    cold = _plans(url, body, 2, 1)
    seconds, _ = _in_process(_problem(body), seed, budget_s)
    return cold, seconds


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

    calls.wall_s = _concurrent(len(vehicles), work)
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
        _, answer, _ = _post_plan(client, url, _plan_body("open-water", seed + i, budget_s))
        if answer["status"] != "EXACT":
            raise SystemExit(f"open-water plan for a vehicle: {answer['status']}")
        out[i] = Vehicle(answer["plan_id"], answer["version"], answer["trajectory"])

    _concurrent(n, work)
    return [v for v in out if v is not None]


def _row(label: str, calls: Calls, n_clients: int) -> str:
    lat = calls.latencies
    rate = len(lat) / calls.wall_s if calls.wall_s > 0 else float("nan")
    outcomes = ", ".join(f"{k} {v}" for k, v in sorted(calls.outcomes.items()))
    late = f"; {calls.accepted_202} via 202" if calls.accepted_202 else ""
    size = f"{np.median(calls.sizes) / 1000:7.0f}" if calls.sizes else f"{'-':>7}"
    return (f"{label:30} {n_clients:>7} {len(lat):>4} {_pct(lat, 50):8.3f} {_pct(lat, 95):8.3f}"
            f" {_pct(lat, 99):8.3f} {rate:7.3f} {_pct(calls.inner, 50):8.3f}"
            f" {_pct(calls.extra(), 50):8.3f} {size}  {outcomes}{late}")


HEADER = (f"{'what':30} {'clients':>7} {'n':>4} {'p50 s':>8} {'p95 s':>8} {'p99 s':>8}"
          f" {'per s':>7} {'inner s':>8} {'extra s':>8} {'kB':>7}  outcomes")
LEGEND = ("per s: calls/s over the series' wall time; inner s: median of the planner's own"
          " time (the plan's stats.timings.total_s, the re-plan's stats.latency_ms); extra s:"
          " median of latency - inner (HTTP, JSON, store, process hand-over, queueing);"
          " kB: median answer size")


def _overhead(label: str, http: Calls, local: Calls, goal: float | None = None) -> str:
    h, p = float(np.median(http.latencies)), float(np.median(local.latencies))
    ratio = h / p
    extra = float(np.median(http.extra()))
    line = (f"{label}: HTTP / in-process median {h:.3f} s / {p:.3f} s = {ratio:.4f}"
            f" (overhead {100 * (ratio - 1):+.2f} %, {1000 * (h - p):+.0f} ms); latency beyond"
            f" the worker's own planning time: median {1000 * extra:.0f} ms ="
            f" {100 * extra / h:.2f} % of /plan")
    if goal is not None:
        line += (f"; goal < {100 * goal:.0f} %: "
                 + ("met" if ratio - 1 < goal else "NOT met"))
    return line


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="no maze-like and no 16 clients; fewer plans and re-plans")
    parser.add_argument("--plans", type=int, default=None,
                        help="plans at 1 client (default 5, --quick 3)")
    parser.add_argument("--rounds", type=int, default=None,
                        help="re-plans per vehicle (default 12, --quick 6)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--time-budget", type=float, default=30.0)
    parser.add_argument("--replan-only", action="store_true",
                        help="only the /replan part (its vehicles' plans, then the rounds)")
    parser.add_argument("--replan-workers", type=int, default=None,
                        help="the server's re-planning processes (default: its default)")
    parser.add_argument("--dump", type=Path, default=None,
                        help="write every answered re-plan's figures to this JSON file")
    args = parser.parse_args()
    n_plans = args.plans or (3 if args.quick else 5)
    rounds = args.rounds or (6 if args.quick else 12)
    levels = (1, 4) if args.quick else (1, 4, 16)
    print(f"machine: {os.cpu_count()} cores (os.cpu_count()), Python"
          f" {sys.version.split()[0]}, {_load()} at the start; every figure below comes"
          f" from this one run{' (--quick)' if args.quick else ''}", flush=True)
    replanning = args.replan_workers or Settings().replan_workers
    print(f"re-planning processes: {replanning}"
          f"{'' if args.replan_workers else ' (the default)'}", flush=True)
    with tempfile.TemporaryDirectory(prefix="rksp-bench-") as tmp:
        defaults = Settings()
        server = Server(Path(tmp), {"RKSP_WORKERS": "2", "RKSP_QUEUE_LIMIT": "64",
                                    "RKSP_REPLAN_WORKERS": str(replanning),
                                    "RKSP_PLANNING_NICE": str(defaults.planning_nice),
                                    "RKSP_WARM_NODE_COUNTS": ",".join(
                                        map(str, defaults.warm_node_counts))})
        try:
            if args.replan_only:
                _run_replans(server, rounds, args.seed, args.time_budget, args.dump)
            else:
                _run(server, n_plans, rounds, levels, args.seed, args.time_budget,
                     args.quick, args.dump)
        finally:
            server.stop()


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


def _replan_phase(url: str, rounds: int, seed: int, budget: float, dump: Path | None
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


def _replan_summary(one: Calls, one_first: list[float], four: Calls,
                    four_first: list[float]) -> None:
    p95 = _pct(four.latencies, 95)
    print(f"/replan p95 with 4 vehicles at once: {1000 * p95:.0f} ms; goal <"
          f" {1000 * REPLAN_P95_GOAL_S:.0f} ms: "
          + ("met" if p95 < REPLAN_P95_GOAL_S else "NOT met"))
    others = sum(v for calls in (one, four) for k, v in calls.outcomes.items()
                 if k != "REPLANNED")
    later = _later(four, four_first)
    print(f"  re-plans not REPLANNED: {others} of {len(one.latencies) + len(four.latencies)};"
          f" each session's first call: 1 vehicle {1000 * one_first[0]:.0f} ms,"
          f" 4 vehicles median {1000 * np.median(four_first):.0f} ms; later calls at 4"
          f" vehicles p50 {1000 * _pct(later, 50):.0f} ms, p95 {1000 * _pct(later, 95):.0f} ms;"
          f" 1 vehicle, latency beyond the re-planner's own time: median"
          f" {1000 * _pct(one.extra(), 50):.0f} ms")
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
    return "; ".join(f"{name} {_pct(v, 50):.1f} / {_pct(v, 95):.1f}"
                     for name, v in columns.items())


def _run_replans(server: Server, rounds: int, seed: int, budget: float,
                 dump: Path | None) -> None:
    """``--replan-only``: the server, its vehicles' plans and the /replan rounds."""
    server.start()
    one, one_first, four, four_first = _replan_phase(server.url, rounds, seed, budget, dump)
    print()
    print(HEADER)
    print(_row("/replan to the repaired plan", one, 1))
    print(_row("/replan to the repaired plan", four, 4))
    print(LEGEND)
    _replan_summary(one, one_first, four, four_first)
    print(f"{_load()} at the end (above {os.cpu_count()}: other processes shared the cores)")


def _run(server: Server, n_plans: int, rounds: int, levels: tuple[int, ...], seed: int,
         budget: float, quick: bool, dump: Path | None) -> None:
    ready_s = server.start()
    ready = server.ready
    url = server.url
    print(f"server: rksp serve, RKSP_WORKERS=2, RKSP_QUEUE_LIMIT=64, planning niceness as"
          f" by default, own data dir;"
          f" seed {seed}, time_budget_s {budget:g}, refine on", flush=True)
    water = _plan_body("open-water", seed, budget)

    # cold: the first plans of a fresh server (one per worker, if the pool spreads them)
    cold = Calls()
    with httpx.Client(timeout=WAIT_S + 60.0) as client:
        for _ in range(2):
            _post_plan(client, url, water, cold)
    local_first, _ = _in_process(_problem(water), seed, budget)

    rows: list[str] = []
    http1, local1 = _interleaved(url, "open-water", seed, budget, n_plans)
    rows.append(_row("/plan open-water", http1, 1))
    by_level = {1: http1}
    for clients in levels[1:]:
        by_level[clients] = _plans(url, water, clients, max(1, 8 // clients))
        rows.append(_row("/plan open-water", by_level[clients], clients))
    rows.append(_row("in-process plan() open-water", local1, 1))
    maze: tuple[Calls, Calls] | None = None
    maze_cold: tuple[Calls, float] | None = None
    if not quick:
        maze_cold = _warm_maze(url, seed, budget)
        maze = _interleaved(url, "maze-like", seed, budget, 3)
        rows.append(_row("/plan maze-like", maze[0], 1))
        rows.append(_row("in-process plan() maze-like", maze[1], 1))

    one, one_first, four, four_first = _replan_phase(url, rounds, seed, budget, dump)
    rows.append(_row("/replan to the repaired plan", one, 1))
    rows.append(_row("/replan to the repaired plan", four, 4))

    print()
    print(HEADER)
    for line in rows:
        print(line)
    print(LEGEND)
    print()
    print(_overhead("overhead open-water, 1 client", http1, local1))
    for clients, calls in by_level.items():
        if clients > 1:
            print(f"  at {clients} clients (queueing included, 2 workers): median /plan"
                  f" {np.median(calls.latencies):.3f} s ="
                  f" {np.median(calls.latencies) / np.median(local1.latencies):.2f} x"
                  f" in-process; throughput {len(calls.latencies) / calls.wall_s:.3f} plans/s"
                  f" = {len(calls.latencies) / calls.wall_s * np.median(local1.latencies):.2f}"
                  " x one in-process planner")
    if maze is not None and maze_cold is not None:
        print(_overhead("overhead maze-like, 1 client", maze[0], maze[1], OVERHEAD_GOAL))
        cold_http, cold_local = maze_cold
        print(f"  not counted: each side's first maze-like plans (both workers at once:"
              f" {', '.join(f'{v:.1f}' for v in cold_http.latencies)} s; in this process"
              f" {cold_local:.1f} s), in which every process builds the NPO solver of the"
              f" plan's node count once")
    else:
        print("overhead maze-like: skipped (--quick); the goal (< 5 %) is not measured")
    _replan_summary(one, one_first, four, four_first)
    print(f"cold: process start to /readyz 200 {ready_s:.2f} s (workers' warm-up"
          f" {', '.join(f'{w:.2f}' for w in ready['workers_warm_s'])} s);"
          f" first /plan {cold.latencies[0]:.3f} s (planner {cold.inner[0]:.3f} s), second"
          f" {cold.latencies[1]:.3f} s (planner {cold.inner[1]:.3f} s), later median"
          f" {np.median(http1.latencies):.3f} s (1 client); in-process first"
          f" {local_first:.3f} s, later median {np.median(local1.latencies):.3f} s")
    print(f"{_load()} at the end (above {os.cpu_count()}: other processes shared the cores)")


def _later(calls: Calls, firsts: list[float]) -> list[float]:
    """The latencies without each session's first call."""
    rest = list(calls.latencies)
    for value in firsts:
        rest.remove(value)
    return rest


if __name__ == "__main__":
    main()
