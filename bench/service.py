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
import os
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from bench.service_calls import (
    HEADER,
    LEGEND,
    WAIT_S,
    Calls,
    concurrent,
    load_average,
    plan_body,
    post_plan,
    row,
)
from bench.service_replans import replan_phase, replan_summary
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.outcome import Rejection
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.pipeline import plan
from rksp.planner.rkp.planner import RKPSettings
from rksp.service.convert import problem_of
from rksp.service.launch import ServerProcess as Server
from rksp.service.settings import Settings
from rksp_client.types import PlanRequest

ROOT = Path(__file__).resolve().parents[1]
#: s, how long a POST /plan may hold (the wire's largest wait)


OVERHEAD_GOAL = 0.05
#: the re-plan pattern: first call at t (s), the sphere's lead ahead of t (s), the step


def _plans(url: str, body: dict[str, Any], clients: int, per_client: int) -> Calls:
    """``clients`` concurrent clients, each planning ``per_client`` times in a row."""
    calls = Calls()

    def work(_: int, client: httpx.Client, barrier: threading.Barrier) -> None:
        barrier.wait()
        for _ in range(per_client):
            post_plan(client, url, body, calls)

    calls.wall_s = concurrent(clients, work)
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
    body = plan_body(name, seed, budget_s)
    problem = _problem(body)
    http, local = Calls(), Calls()
    started = time.perf_counter()
    with httpx.Client(timeout=WAIT_S + 60.0) as client:
        for _ in range(n):
            post_plan(client, url, body, http)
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
    body = plan_body("maze-like", seed, budget_s)
    cold = _plans(url, body, 2, 1)
    seconds, _ = _in_process(_problem(body), seed, budget_s)
    return cold, seconds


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
          f" {sys.version.split()[0]}, {load_average()} at the start; every figure below comes"
          f" from this one run{' (--quick)' if args.quick else ''}", flush=True)
    replanning = args.replan_workers or Settings().replan_workers
    print(f"re-planning processes: {replanning}"
          f"{'' if args.replan_workers else ' (the default)'}", flush=True)
    with tempfile.TemporaryDirectory(prefix="rksp-bench-") as tmp:
        defaults = Settings()
        server = Server(Path(tmp), {"RKSP_WORKERS": "2", "RKSP_QUEUE_LIMIT": "64",
                                    "RKSP_REPLAN_WORKERS": str(replanning),
                                    "RKSP_PLANNING_NICE": str(defaults.planning_nice),
                                    "RKSP_PLANNING_IDLE": str(int(defaults.planning_idle)),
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


def _run_replans(server: Server, rounds: int, seed: int, budget: float,
                 dump: Path | None) -> None:
    """``--replan-only``: the server, its vehicles' plans and the /replan rounds."""
    server.start()
    one, one_first, four, four_first = replan_phase(server.url, rounds, seed, budget, dump)
    print()
    print(HEADER)
    print(row("/replan to the repaired plan", one, 1))
    print(row("/replan to the repaired plan", four, 4))
    print(LEGEND)
    replan_summary(one, one_first, four, four_first)
    print(f"{load_average()} at the end (above {os.cpu_count()}: other processes shared the cores)")


def _run(server: Server, n_plans: int, rounds: int, levels: tuple[int, ...], seed: int,
         budget: float, quick: bool, dump: Path | None) -> None:
    ready_s = server.start()
    ready = server.ready
    url = server.url
    print(f"server: rksp serve, RKSP_WORKERS=2, RKSP_QUEUE_LIMIT=64, planning niceness as"
          f" by default, own data dir;"
          f" seed {seed}, time_budget_s {budget:g}, refine on", flush=True)
    water = plan_body("open-water", seed, budget)

    # cold: the first plans of a fresh server (one per worker, if the pool spreads them)
    cold = Calls()
    with httpx.Client(timeout=WAIT_S + 60.0) as client:
        for _ in range(2):
            post_plan(client, url, water, cold)
    local_first, _ = _in_process(_problem(water), seed, budget)

    rows: list[str] = []
    http1, local1 = _interleaved(url, "open-water", seed, budget, n_plans)
    rows.append(row("/plan open-water", http1, 1))
    by_level = {1: http1}
    for clients in levels[1:]:
        by_level[clients] = _plans(url, water, clients, max(1, 8 // clients))
        rows.append(row("/plan open-water", by_level[clients], clients))
    rows.append(row("in-process plan() open-water", local1, 1))
    maze: tuple[Calls, Calls] | None = None
    maze_cold: tuple[Calls, float] | None = None
    if not quick:
        maze_cold = _warm_maze(url, seed, budget)
        maze = _interleaved(url, "maze-like", seed, budget, 3)
        rows.append(row("/plan maze-like", maze[0], 1))
        rows.append(row("in-process plan() maze-like", maze[1], 1))

    one, one_first, four, four_first = replan_phase(url, rounds, seed, budget, dump)
    rows.append(row("/replan to the repaired plan", one, 1))
    rows.append(row("/replan to the repaired plan", four, 4))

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
    replan_summary(one, one_first, four, four_first)
    print(f"cold: process start to /readyz 200 {ready_s:.2f} s (workers' warm-up"
          f" {', '.join(f'{w:.2f}' for w in ready['workers_warm_s'])} s);"
          f" first /plan {cold.latencies[0]:.3f} s (planner {cold.inner[0]:.3f} s), second"
          f" {cold.latencies[1]:.3f} s (planner {cold.inner[1]:.3f} s), later median"
          f" {np.median(http1.latencies):.3f} s (1 client); in-process first"
          f" {local_first:.3f} s, later median {np.median(local1.latencies):.3f} s")
    print(f"{load_average()} at the end (above {os.cpu_count()}: other processes shared the cores)")


if __name__ == "__main__":
    main()
