"""The scale-out runner: plans through RQ on a shared Redis to ``rksp worker`` processes.

Several API replicas and several workers (on several machines) share one
Redis (``RKSP_REDIS_URL``): the sessions (:mod:`rksp.service.store_redis`),
the plan queue (RQ queue :data:`QUEUE`), the jobs' progress and cancel flags
(:mod:`rksp.service.events_redis`), and each running job's heartbeat.  Any
replica answers for any plan: its state comes from the RQ job, its progress
from the event list.

A worker that dies mid-job (killed, its machine lost) stops the job's
heartbeat (``{prefix}alive:{plan_id}``, refreshed every second by the job,
expiring after :data:`ALIVE_TTL_S`).  Every replica's watchdog looks at the
started jobs each :data:`WATCH_S`: a job without a heartbeat is re-queued
once (event ``requeued``) and, if that attempt dies too, failed loudly
(event ``done`` with status ``FAILED``; ``GET`` answers 500 with the reason).
RQ's own abandoned-job clean-up would take minutes; a vehicle waiting for
its plan should not.

Re-plans do not go through RQ: they run in the replica's own warm re-planning
process (as in the embedded runner), which any replica can do since the
session is in Redis.  Latency decides: an RQ job is a fork per job and a
round trip through the queue, and the warm section solvers would be lost
with each forked work horse.
"""

from __future__ import annotations

import asyncio
import logging
import math
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any

import redis
from rq import Queue, Worker
from rq.job import Job, JobStatus
from rq.registry import StartedJobRegistry

from rksp.service import replan_jobs
from rksp.service.events_redis import RedisEventHub, cancel_key
from rksp.service.pools import ReplanPool
from rksp.service.runner import (
    CANCELLED,
    FAILED,
    FINISHED,
    PENDING,
    RUNNING,
    JobView,
    QueueFullError,
    budget_of,
)
from rksp.service.settings import Settings
from rksp.service.store import SessionStore, open_store

QUEUE = "rksp-plans"   # the RQ queue of plan jobs
PREFIX = "rksp:"       # of every key rksp keeps in Redis
ALIVE_TTL_S = 10.0     # s a job's heartbeat lives without a refresh
WATCH_S = 1.0          # s between two looks of a replica's watchdog
MAX_ATTEMPTS = 2       # runs of a plan job before a dead worker fails it
JOB_MARGIN_S = 120.0   # s a job may run past its budget (compiling) before RQ kills it
LOG = logging.getLogger("rksp.runner_rq")
_STATES = {JobStatus.QUEUED: PENDING, JobStatus.DEFERRED: PENDING,
           JobStatus.SCHEDULED: PENDING, JobStatus.CREATED: PENDING,
           JobStatus.STARTED: RUNNING, JobStatus.FINISHED: FINISHED,
           JobStatus.FAILED: FAILED, JobStatus.STOPPED: FAILED,
           JobStatus.CANCELED: CANCELLED}


def alive_key(plan_id: str) -> str:
    """The heartbeat key of a running plan job."""
    return f"{PREFIX}alive:{plan_id}"


def job_key(plan_id: str) -> str:
    """The key naming the RQ job that now carries a plan (a re-queued one has a new id)."""
    return f"{PREFIX}job:{plan_id}"


class RQRunner:
    """:class:`rksp.service.runner.PlanRunner` over RQ (see the module docstring)."""

    def __init__(self, settings: Settings,
                 on_outcome: Callable[[str], None] | None = None) -> None:
        if not settings.redis_url:
            raise ValueError("the scale-out runner needs RKSP_REDIS_URL")
        self.settings, self.on_outcome = settings, on_outcome
        self.redis = redis.Redis.from_url(settings.redis_url)
        self.queue = Queue(QUEUE, connection=self.redis)
        self.store: SessionStore = open_store(settings.data_dir, settings.redis_url,
                                              settings.session_ttl_s)
        self.events = RedisEventHub(self.redis, PREFIX, settings.session_ttl_s)
        self._ttl = int(settings.session_ttl_s)
        self._mine: set[str] = set()          # plans this replica queued, not yet told
        self._lock = threading.Lock()
        self._refinements: set[str] = set()
        self._stop = threading.Event()
        self._replans = ReplanPool(settings)
        self._watchdog = threading.Thread(target=self._watch, name="rksp-watchdog",
                                          daemon=True)
        self._watchdog.start()

    def warm(self) -> list[float]:
        """Warm this replica's re-planning processes; their warm-up times (s).  The plan
        workers warm themselves (``rksp worker``)."""
        return [f.result() or 0.0 for f in self._replans.warm()]

    def planning_workers(self) -> int:
        """The ``rksp worker`` processes registered on the plan queue now."""
        return int(Worker.count(queue=self.queue))

    def queue_depth(self) -> int:
        """Plans waiting or running, over every replica and worker (the re-plans'
        refinements, which share the queue, included)."""
        return len(self.queue) + StartedJobRegistry(queue=self.queue).count

    def refinements_in_flight(self) -> int:
        """The re-plan refinements this replica queued that wait or run."""
        with self._lock:
            ids = list(self._refinements)
        jobs = Job.fetch_many(ids, connection=self.redis) if ids else []
        waiting = {job.id for job in jobs
                   if job is not None and not (job.is_finished or job.is_failed
                                               or job.is_canceled or job.is_stopped)}
        with self._lock:
            self._refinements &= waiting | (self._refinements - set(ids))
            return len(self._refinements)

    def submit_plan(self, plan_id: str, owner: str, scenario: dict[str, Any],
                    options: dict[str, Any]) -> None:
        """Queue a plan for the workers (``QueueFullError`` when ``queue_limit`` plans
        wait or run)."""
        if self.queue_depth() >= self.settings.queue_limit:
            raise QueueFullError(self._soonest_end())
        self._enqueue(plan_id, owner, scenario, options, attempt=1)
        with self._lock:
            self._mine.add(plan_id)

    def _enqueue(self, plan_id: str, owner: str, scenario: dict[str, Any],
                 options: dict[str, Any], attempt: int) -> Job:
        budget = budget_of(options, self.settings)
        job_id = plan_id if attempt == 1 else f"{plan_id}-{attempt}"
        job = self.queue.enqueue_call(
            "rksp.service.worker.plan_job", args=(plan_id, owner, scenario, options, budget),
            job_id=job_id, timeout=int(budget + JOB_MARGIN_S), result_ttl=self._ttl,
            failure_ttl=self._ttl, ttl=self._ttl,
            meta={"plan_id": plan_id, "owner": owner, "attempt": attempt,
                  "budget_s": budget})
        self.redis.set(job_key(plan_id), job_id, ex=self._ttl)
        return job

    def _soonest_end(self) -> int:
        """Seconds (>= 1) until a running job's budget ends."""
        now = time.time()
        ends = [job.started_at.timestamp() + float(job.meta.get("budget_s", 30.0)) - now
                for job in self._started_jobs() if job.started_at is not None]
        return max(1, math.ceil(min(ends))) if ends else 1

    def _started_jobs(self) -> list[Job]:
        ids = StartedJobRegistry(queue=self.queue).get_job_ids(cleanup=False)
        return [j for j in Job.fetch_many(ids, connection=self.redis) if j is not None]

    def _job(self, plan_id: str) -> Job | None:
        job_id = self.redis.get(job_key(plan_id))
        if job_id is None:
            return None
        text = job_id.decode() if isinstance(job_id, bytes) else str(job_id)
        found: Job | None = Job.fetch_many([text], connection=self.redis)[0]
        return found

    def view(self, plan_id: str) -> JobView | None:
        """The plan's job as RQ knows it (None: none, or expired)."""
        job = self._job(plan_id)
        if job is None:
            return None
        state = _STATES.get(job.get_status(), FAILED)
        failure = None
        if state == FAILED:
            failure = job.meta.get("failure") or _last_line(job)
        return JobView(plan_id, str(job.meta.get("owner", "")), state, failure)

    async def wait(self, plan_id: str, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` s for the job to end; True if it did."""
        deadline = time.monotonic() + timeout_s
        while True:
            view = await asyncio.to_thread(self.view, plan_id)
            if view is None or not view.active:
                return True
            if time.monotonic() >= deadline:
                return False
            await asyncio.sleep(min(0.1, max(deadline - time.monotonic(), 0.0)))

    def cancel(self, plan_id: str) -> bool:
        """Set the plan's cancel flag (a running worker stops at its deadline's next
        look); True when the job had not started and is now withdrawn."""
        self.redis.set(cancel_key(PREFIX, plan_id), 1, ex=self._ttl)
        job = self._job(plan_id)
        if job is None or job.get_status() not in (JobStatus.QUEUED, JobStatus.DEFERRED,
                                                   JobStatus.SCHEDULED):
            return False
        job.cancel()
        return True

    def submit_replan(self, owner: str, request: dict[str, Any],
                      budget_s: float) -> Future[replan_jobs.ReplanReply]:
        """Run a re-plan in this replica's warm re-planning process."""
        return self._replans.replan(owner, request, budget_s)

    def submit_replan_refinement(self, owner: str, request: dict[str, Any],
                                 budget_s: float, repaired: int) -> None:
        """Queue the refinement of a re-plan's new section (stored as version
        ``repaired``) for the workers, after its answer
        (:func:`rksp.service.replan_jobs.run_replan_refinement`)."""
        job = self.queue.enqueue_call("rksp.service.replan_jobs.run_replan_refinement",
                                args=(owner, request, budget_s, repaired),
                                timeout=int(budget_s + JOB_MARGIN_S), result_ttl=self._ttl,
                                failure_ttl=self._ttl, ttl=self._ttl,
                                meta={"plan_id": request.get("plan_id"), "owner": owner,
                                      "attempt": MAX_ATTEMPTS, "budget_s": budget_s,
                                      "kind": "replan_refinement"})
        with self._lock:
            self._refinements.add(job.id)

    def _watch(self) -> None:
        while not self._stop.wait(WATCH_S):
            try:
                for job in self._started_jobs():
                    self._check_alive(job)
                self._tell_outcomes()
            except redis.RedisError:
                continue            # Redis away for a moment: look again next time
            except Exception:       # a watchdog must not die quietly: say why, go on
                LOG.exception("the watchdog's look at the started jobs failed")

    def _check_alive(self, job: Job) -> None:
        if job.meta.get("kind") == "replan_refinement":
            return      # no heartbeat: one lost with its worker leaves the repaired plan
        plan_id = str(job.meta.get("plan_id", job.id))
        started = job.started_at.timestamp() if job.started_at is not None else time.time()
        if time.time() - started < ALIVE_TTL_S or self.redis.exists(alive_key(plan_id)):
            return
        if not self.redis.set(f"{PREFIX}recover:{job.id}", 1, nx=True, ex=300):
            return                  # another replica is on it
        StartedJobRegistry(queue=self.queue).remove_executions(job)
        attempt = int(job.meta.get("attempt", 1))
        reason = f"the worker running attempt {attempt} stopped (no heartbeat for" \
                 f" {ALIVE_TTL_S:g} s)"
        job.meta["failure"] = reason
        job.save_meta()
        job.set_status(JobStatus.FAILED)
        if attempt < MAX_ATTEMPTS:
            scenario, options = job.args[2], job.args[3]
            self._enqueue(plan_id, str(job.meta.get("owner", "")), scenario, options,
                          attempt + 1)
            self.events.publish(plan_id, {"event": "requeued", "attempt": attempt + 1,
                                          "reason": reason})
        else:
            self.events.publish(plan_id, {"event": "done", "status": FAILED,
                                          "message": f"{reason}; not re-run again"})

    def _tell_outcomes(self) -> None:
        with self._lock:
            mine = list(self._mine)
        for plan_id in mine:
            view = self.view(plan_id)
            if view is not None and view.active:
                continue
            with self._lock:
                self._mine.discard(plan_id)
            if self.on_outcome is not None and view is not None:
                outcome = self.view_outcome(plan_id, view)
                self.on_outcome(outcome)

    def view_outcome(self, plan_id: str, view: JobView) -> str:
        """A finished plan's final status: the job's return value, or its state."""
        job = self._job(plan_id)
        if view.state == FINISHED and job is not None:
            return str(job.return_value() or FINISHED)
        return view.state

    def close(self) -> None:
        """Stop the watchdog and the re-planning process."""
        self._stop.set()
        self._watchdog.join(timeout=5.0)
        self._replans.close()
        self.store.close()
        self.redis.close()


def _last_line(job: Job) -> str | None:
    result = job.latest_result()
    text = getattr(result, "exc_string", None)
    if not text:
        return None
    lines = [line for line in str(text).strip().splitlines() if line.strip()]
    return lines[-1] if lines else None


__all__ = ["ALIVE_TTL_S", "PREFIX", "QUEUE", "RQRunner", "alive_key", "job_key"]
