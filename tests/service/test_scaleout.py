"""Scale-out for real: two API replicas and two ``rksp worker`` processes on one Redis.

Redis is the local server's (127.0.0.1:6379), database 14, flushed before and
after; it is never restarted (it keeps nothing on disk).  In order: plan
through replica A, re-plan through replica B; stop A, B still serves the
session; kill the worker running a job (SIGKILL of its process group), the
job is re-run on the other worker; restart every replica and worker, the
sessions are intact.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
import redis
from rq.job import Job

from rksp.planner.core.scenario import builtin_scenario
from rksp.service.launch import ServerProcess, WorkerProcess
from rksp.service.runner_rq import ALIVE_TTL_S

REDIS_URL = "redis://127.0.0.1:6379/14"
ENV = {"RKSP_REDIS_URL": REDIS_URL, "RKSP_REPLAN_BUDGET_S": "5"}


class Topology:
    """Replicas A and B and workers w1, w2, each with its own data directory."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.replicas = {name: ServerProcess(root / name, ENV) for name in ("a", "b")}
        self.workers = {name: WorkerProcess(name, {**ENV, "RKSP_DATA_DIR": str(root / name)},
                                            root / f"{name}.log") for name in ("w1", "w2")}

    def start(self) -> None:
        processes = [*self.workers.values(), *self.replicas.values()]
        with ThreadPoolExecutor(len(processes)) as pool:   # they warm up side by side
            list(pool.map(lambda process: process.start(), processes))

    def restart(self) -> None:
        for process in [*self.replicas.values(), *self.workers.values()]:
            process.stop()
        self.replicas = {name: ServerProcess(self.root / name, ENV) for name in self.replicas}
        self.start()

    def stop(self) -> None:
        for process in [*self.replicas.values(), *self.workers.values()]:
            process.stop()

    def url(self, name: str) -> str:
        return self.replicas[name].url


@pytest.fixture(scope="module")
def redis_db() -> Iterator[redis.Redis]:
    client = redis.Redis.from_url(REDIS_URL)
    client.flushdb()
    yield client
    client.flushdb()
    client.close()


@pytest.fixture(scope="module")
def topology(tmp_path_factory: pytest.TempPathFactory,
             redis_db: redis.Redis) -> Iterator[Topology]:
    running = Topology(tmp_path_factory.mktemp("scaleout"))
    try:
        running.start()
        yield running
    finally:
        running.stop()


@pytest.fixture(scope="module")
def planned(topology: Topology) -> dict[str, Any]:
    body = {**builtin_scenario("open-water"),
            "options": {"seed": 1, "wait_s": 120.0}}
    response = httpx.post(f"{topology.url('a')}/plan", json=body, timeout=150.0)
    assert response.status_code == 200, response.text
    return dict(response.json())


def test_plan_through_a_replan_through_b(topology: Topology,
                                         planned: dict[str, Any]) -> None:
    assert planned["status"] == "EXACT" and planned["version"] == 2
    ready = httpx.get(f"{topology.url('a')}/readyz", timeout=30.0).json()
    assert ready["status"] == "ready" and ready["planning_workers"] == 2   # over Redis
    seen_by_b = httpx.get(f"{topology.url('b')}/plans/{planned['plan_id']}", timeout=30.0)
    assert seen_by_b.status_code == 200
    assert len(seen_by_b.json()["trajectory"]) == len(planned["trajectory"])
    samples = planned["trajectory"]
    k = int(np.searchsorted([s["t"] for s in samples], 150.0))
    sphere = {"id": "drop", "type": "sphere", "center": samples[k]["position"], "radius": 10.0}
    answer = httpx.post(f"{topology.url('b')}/replan", timeout=60.0, json={
        "plan_id": planned["plan_id"], "version": 2, "t": 60.0, "add": [sphere]})
    assert answer.status_code == 200, answer.text
    assert answer.json()["status"] == "REPLANNED", answer.json()["stats"]
    assert answer.json()["version"] == 3
    # replica A sees B's version at once: the session is in Redis (4 once the repaired
    # plan's refinement, done by a worker, has landed)
    latest = httpx.get(f"{topology.url('a')}/plans/{planned['plan_id']}", timeout=30.0)
    assert latest.json()["version"] in (3, 4)
    # B counts the refinement it queued until a worker has done it
    assert _refinements_in_flight(topology.url("b")) in (0, 1)
    deadline = time.monotonic() + 60.0
    while _refinements_in_flight(topology.url("b")) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _refinements_in_flight(topology.url("b")) == 0
    final = httpx.get(f"{topology.url('a')}/plans/{planned['plan_id']}", timeout=30.0)
    assert final.json()["version"] == 4


def _refinements_in_flight(url: str) -> int:
    text = httpx.get(f"{url}/metrics", timeout=30.0).text
    line = next(x for x in text.splitlines() if x.startswith("rksp_refinements_in_flight "))
    return int(float(line.split()[1]))


def test_b_serves_the_session_when_a_is_gone(topology: Topology,
                                             planned: dict[str, Any]) -> None:
    topology.replicas["a"].stop()
    latest = httpx.get(f"{topology.url('b')}/plans/{planned['plan_id']}", timeout=30.0)
    assert latest.status_code == 200 and latest.json()["version"] in (3, 4)
    stale = httpx.post(f"{topology.url('b')}/replan", timeout=60.0, json={
        "plan_id": planned["plan_id"], "version": 2, "t": 50.0, "remove": ["drop"]})
    assert stale.status_code == 409


def _events(url: str, plan_id: str) -> list[dict[str, Any]]:
    with httpx.stream("GET", f"{url}/plans/{plan_id}/events", timeout=120.0) as reply:
        return [json.loads(line[5:]) for line in reply.iter_lines()
                if line.startswith("data:")]


def test_a_job_whose_worker_dies_is_run_again(topology: Topology,
                                              redis_db: redis.Redis) -> None:
    # a job of some seconds (the maze, refined), so that it is still running when killed
    body = {**builtin_scenario("maze-like"),
            "options": {"seed": 2, "refine": True, "time_budget_s": 60.0, "wait_s": 0.0}}
    accepted = httpx.post(f"{topology.url('b')}/plan", json=body, timeout=30.0)
    assert accepted.status_code == 202, accepted.text
    plan_id = accepted.json()["plan_id"]
    deadline = time.monotonic() + 60.0
    while (job := Job.fetch(plan_id, connection=redis_db)).worker_name is None:
        assert time.monotonic() < deadline, "no worker took the job"
        time.sleep(0.05)
    victim = job.worker_name
    topology.workers[victim].kill()          # its work horse has started planning
    killed_s = time.monotonic()
    events = _events(topology.url("b"), plan_id)
    names = [e["event"] for e in events]
    assert "requeued" in names, names
    requeued = events[names.index("requeued")]
    assert requeued["attempt"] == 2 and "no heartbeat" in requeued["reason"]
    assert events[-1]["event"] == "done" and events[-1]["status"] == "EXACT", events[-1]
    final = httpx.get(f"{topology.url('b')}/plans/{plan_id}", timeout=30.0)
    assert final.status_code == 200 and final.json()["status"] == "EXACT"
    rerun = Job.fetch(f"{plan_id}-2", connection=redis_db)
    assert rerun.worker_name not in (None, victim)
    # found within the heartbeat's life and a look of the watchdog, not RQ's minutes
    assert time.monotonic() - killed_s < 120.0
    assert ALIVE_TTL_S <= 10.0
    # a new worker in its place (the dead one's name stays registered until it expires)
    topology.workers[victim] = WorkerProcess(f"{victim}-new", ENV, topology.root / "new.log")
    topology.workers[victim].start()


def test_sessions_survive_a_restart_of_every_replica_and_worker(
        topology: Topology, planned: dict[str, Any]) -> None:
    before = httpx.get(f"{topology.url('b')}/plans/{planned['plan_id']}", timeout=30.0).json()
    topology.restart()
    for name in ("a", "b"):
        after = httpx.get(f"{topology.url(name)}/plans/{planned['plan_id']}", timeout=30.0)
        assert after.status_code == 200
        assert after.json()["version"] == before["version"]
        assert after.json()["trajectory"] == before["trajectory"]
