"""``rksp worker``: a scale-out planning worker, taking plan jobs from RQ on Redis.

The worker opens the session store, the event sink and the cancel flags in
Redis (``RKSP_REDIS_URL``: required), warms the compiled model once (the
closed-loop step, its rollouts, the tracker), and only then starts RQ's
worker loop.  RQ forks a work horse per job: the horse inherits the warm
process, so no job compiles or loads anything the worker loaded.

Each job (:func:`plan_job`) refreshes its heartbeat key every second while it
runs, so the API replicas' watchdog (:mod:`rksp.service.runner_rq`) can tell a
job whose worker died from one that is slow.  RQ kills a horse that runs
past its budget plus :data:`rksp.service.runner_rq.JOB_MARGIN_S`: the hard
backstop behind the deadline the planner enforces itself.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import sys
import threading
from typing import Any

import redis
from rq import Queue, Worker

from rksp.service import jobs
from rksp.service.events_redis import RedisEventSink, redis_cancel_check
from rksp.service.runner_rq import ALIVE_TTL_S, PREFIX, QUEUE, alive_key
from rksp.service.settings import Settings, SettingsError
from rksp.service.store import open_store

BEAT_S = 1.0   # s between two heartbeats of a running job

_REDIS: dict[str, redis.Redis] = {}


def _beat(client: redis.Redis, plan_id: str, stop: threading.Event) -> None:
    key = alive_key(plan_id)
    while True:
        with contextlib.suppress(redis.RedisError):   # a lost beat is within the TTL
            client.set(key, os.getpid(), px=int(ALIVE_TTL_S * 1000))
        if stop.wait(BEAT_S):
            return


def plan_job(plan_id: str, owner: str, scenario: dict[str, Any], options: dict[str, Any],
             budget_s: float) -> str:
    """One plan, as RQ runs it in a work horse: :func:`rksp.service.jobs.run_plan`
    with a heartbeat; its final status."""
    client = _REDIS["client"]
    stop = threading.Event()
    beat = threading.Thread(target=_beat, args=(client, plan_id, stop), daemon=True)
    beat.start()
    try:
        return jobs.run_plan(plan_id, owner, scenario, options, budget_s)
    finally:
        stop.set()
        beat.join(timeout=2.0)
        client.delete(alive_key(plan_id))


def prepare(settings: Settings) -> float:
    """Open this worker's connections in Redis and warm it up; the warm-up (s)."""
    if not settings.redis_url:
        raise SettingsError("RKSP_REDIS_URL", "rksp worker needs the Redis the API replicas"
                            " use (e.g. redis://127.0.0.1:6379/0)")
    client = redis.Redis.from_url(settings.redis_url)
    client.ping()
    _REDIS["client"] = client
    store = open_store(settings.data_dir, settings.redis_url, settings.session_ttl_s)
    jobs.configure_worker(store, RedisEventSink(client, PREFIX, settings.session_ttl_s),
                          redis_cancel_check(client, PREFIX))
    return jobs.warm_up(settings.warm_node_counts)


def run_worker(settings: Settings, *, burst: bool = False, name: str | None = None) -> int:
    """Serve plan jobs until stopped (``burst``: until the queue is empty); 0 on a
    clean stop, 2 on bad settings, 3 when Redis cannot be reached."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    try:
        warm_s = prepare(settings)
    except SettingsError as err:
        print(f"rksp worker: {err}", file=sys.stderr)
        return 2
    except (redis.RedisError, OSError) as err:
        print(f"rksp worker: cannot reach Redis at {settings.redis_url}: {err}",
              file=sys.stderr)
        return 3
    client = _REDIS["client"]
    worker_name = name or f"rksp-{socket.gethostname()}-{os.getpid()}"
    print(f"rksp worker {worker_name}: warm in {warm_s:.2f} s, serving queue {QUEUE!r}",
          file=sys.stderr, flush=True)
    worker = Worker([Queue(QUEUE, connection=client)], connection=client, name=worker_name)
    if client.exists(worker.key) and not client.hexists(worker.key, "death"):
        print(f"rksp worker: a worker named {worker_name!r} is registered already (one that"
              " runs, or one killed without a clean stop: its registration expires within"
              f" {client.ttl(worker.key)} s); give another --name", file=sys.stderr)
        return 2
    worker.work(burst=burst, with_scheduler=False)
    return 0
