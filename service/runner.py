"""The embedded execution: bounded pools of warm worker processes inside the server.

Plans run in a pool of ``settings.workers`` processes; re-plans in a pool of
their own (one process), so a re-plan never waits behind a 30 s plan:
latency decides where re-plans run.  Each process opens the session store
and warms the compiled model when it starts (:func:`rksp.service.jobs.
init_worker`); the processes are spawned, not forked, so none inherits the
server's threads or sockets.  At most ``settings.queue_limit`` plans wait or
run; one more is refused (:class:`QueueFullError`, answered 503 with
``Retry-After``).  The deadline is enforced inside the work (the planner's
own budget, capped by ``settings.max_budget_s``).

With ``RKSP_REDIS_URL`` set, :func:`open_runner` gives the scale-out runner of
:mod:`rksp.service.runner_rq` instead (plans through RQ to ``rksp worker``
processes); both answer the routes through the same methods and
:class:`JobView`.
"""

from __future__ import annotations

import asyncio
import logging
import math
import multiprocessing
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Any, Protocol

from rksp.service import jobs, replan_jobs
from rksp.service.events import EventHub, cancel_flag
from rksp.service.pools import ReplanPool, stop_pool, worker_pool
from rksp.service.settings import Settings


class QueueFullError(Exception):
    """The planning queue is full; retry after ``retry_after_s`` s."""

    def __init__(self, retry_after_s: int) -> None:
        super().__init__(f"the planning queue is full; retry after {retry_after_s} s")
        self.retry_after_s = retry_after_s


#: job states as the API reports them
PENDING, RUNNING, FINISHED, FAILED, CANCELLED = (
    "PENDING", "RUNNING", "FINISHED", "FAILED", "CANCELLED")


@dataclass(frozen=True)
class JobView:
    """A plan job as any API replica sees it: whose it is, its state (one of
    ``PENDING RUNNING FINISHED FAILED CANCELLED``) and, when it failed, why."""

    plan_id: str
    owner: str
    state: str
    failure: str | None = None

    @property
    def active(self) -> bool:
        """Waiting or running."""
        return self.state in (PENDING, RUNNING)


class PlanRunner(Protocol):
    """What the routes need of a runner (embedded or scale-out)."""

    events: Any

    def warm(self) -> list[float]: ...
    def queue_depth(self) -> int: ...
    def refinements_in_flight(self) -> int: ...
    def planning_workers(self) -> int: ...
    def submit_plan(self, plan_id: str, owner: str, scenario: dict[str, Any],
                    options: dict[str, Any]) -> None: ...
    def view(self, plan_id: str) -> JobView | None: ...
    async def wait(self, plan_id: str, timeout_s: float) -> bool: ...
    def cancel(self, plan_id: str) -> bool: ...
    def submit_replan(self, owner: str, request: dict[str, Any],
                      budget_s: float) -> Future[replan_jobs.ReplanReply]: ...
    def submit_replan_refinement(self, owner: str, request: dict[str, Any],
                                 budget_s: float, repaired: int) -> None: ...
    def close(self) -> None: ...


def open_runner(settings: Settings,
                on_outcome: Callable[[str], None] | None = None) -> PlanRunner:
    """The scale-out runner when ``settings.redis_url`` is set, else the embedded one;
    ``on_outcome(status)`` is told each finished plan's final status."""
    if settings.redis_url:
        from rksp.service.runner_rq import RQRunner

        return RQRunner(settings, on_outcome)
    return Runner(settings, on_outcome)


def budget_of(options: dict[str, Any], settings: Settings) -> float:
    """The wall-time budget (s) a plan request gets: its own, capped by the server's."""
    return min(float(options.get("time_budget_s", 30.0)), settings.max_budget_s)


@dataclass
class Job:
    """A plan job as the API process sees it."""

    plan_id: str
    owner: str
    future: Future[str]
    submitted_s: float
    budget_s: float


class Runner:
    """The pools, the table of plan jobs, and their bound."""

    def __init__(self, settings: Settings,
                 on_outcome: Callable[[str], None] | None = None) -> None:
        self.settings = settings
        self.on_outcome = on_outcome
        queue = multiprocessing.get_context("spawn").Queue()
        self.events = EventHub(queue)
        self._plans = worker_pool(settings, settings.workers, queue,
                                  settings.warm_node_counts, settings.planning_nice,
                                  idle=settings.planning_idle)
        self._replans = ReplanPool(settings, queue)
        self._jobs: dict[str, Job] = {}
        self._lock = threading.Lock()
        self._refining = 0
        self.started_s = time.time()

    def warm(self) -> list[float]:
        """Start every worker process and wait for its warm-up; their warm-up times (s)."""
        futures = [self._plans.submit(jobs.worker_warm_s) for _ in range(self.settings.workers)]
        futures += self._replans.warm()
        return [f.result() or 0.0 for f in futures]

    def planning_workers(self) -> int:
        """The planning worker processes (the pool's size)."""
        return self.settings.workers

    def queue_depth(self) -> int:
        """Plans waiting or running."""
        with self._lock:
            return sum(not job.future.done() for job in self._jobs.values())

    def refinements_in_flight(self) -> int:
        """Re-plan refinements waiting or running in the planning pool."""
        with self._lock:
            return self._refining

    def submit_plan(self, plan_id: str, owner: str, scenario: dict[str, Any],
                    options: dict[str, Any]) -> None:
        """Queue a plan (``QueueFullError`` when ``queue_limit`` plans are in flight)."""
        budget = budget_of(options, self.settings)
        with self._lock:
            busy = [j for j in self._jobs.values() if not j.future.done()]
            if len(busy) >= self.settings.queue_limit:
                raise QueueFullError(self._soonest_end(busy))
            future = self._plans.submit(jobs.run_plan, plan_id, owner, scenario, options,
                                        budget)
            job = Job(plan_id, owner, future, time.time(), budget)
            self._jobs[plan_id] = job
            self._forget_finished()
        future.add_done_callback(self._tell_outcome)

    def _tell_outcome(self, done: Future[str]) -> None:
        if self.on_outcome is not None:
            self.on_outcome(view_of_future(done).state if done.cancelled()
                            or done.exception() is not None else done.result())

    def _soonest_end(self, busy: list[Job]) -> int:
        """Seconds (>= 1) until a slot is sure to free: the running jobs' budgets bound
        them, and the first ``workers`` of them run now."""
        now = time.time()
        ends = sorted(j.submitted_s + j.budget_s - now for j in busy)
        return max(1, math.ceil(ends[0])) if ends else 1

    def job(self, plan_id: str) -> Job | None:
        """The plan job of ``plan_id`` this process ran (None: none, or long finished)."""
        with self._lock:
            return self._jobs.get(plan_id)

    def view(self, plan_id: str) -> JobView | None:
        """The job of ``plan_id`` (None: none, or long finished)."""
        job = self.job(plan_id)
        if job is None:
            return None
        state = view_of_future(job.future)
        return JobView(plan_id, job.owner, state.state, state.failure)

    async def wait(self, plan_id: str, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` s for the job to end; True if it did."""
        job = self.job(plan_id)
        if job is None:
            return True
        try:
            await asyncio.wait_for(asyncio.shield(asyncio.wrap_future(job.future)),
                                   timeout=timeout_s)
        except TimeoutError:
            return False
        except Exception:
            return True         # it failed: ended all the same (the view says why)
        return True

    def submit_replan(self, owner: str, request: dict[str, Any],
                      budget_s: float) -> Future[replan_jobs.ReplanReply]:
        """Run a re-plan in the re-planning worker: the future of its answer (which
        raises the job's :class:`rksp.service.jobs.JobError`)."""
        return self._replans.replan(owner, request, budget_s)

    def submit_replan_refinement(self, owner: str, request: dict[str, Any],
                                 budget_s: float, repaired: int) -> None:
        """Refine a re-plan's new section (stored as version ``repaired``) in a planning
        worker, after its answer (:func:`rksp.service.replan_jobs.run_replan_refinement`)."""
        with self._lock:
            self._refining += 1
        try:
            future = self._plans.submit(replan_jobs.run_replan_refinement, owner, request,
                                        budget_s, repaired)
        except BaseException:
            with self._lock:
                self._refining -= 1          # never queued (the pool is shutting down)
            raise
        future.add_done_callback(lambda done: self._refined(request, done))

    def _refined(self, request: dict[str, Any], done: Future[str]) -> None:
        with self._lock:
            self._refining -= 1
        log_refinement(request, done)

    def cancel(self, plan_id: str) -> bool:
        """Withdraw ``plan_id``'s job: raise its cancellation flag (a running worker stops
        at its deadline's next look); True when the job had not started (nothing will
        run), False when it runs or ran."""
        flag = cancel_flag(self.settings.data_dir, plan_id)
        flag.parent.mkdir(parents=True, exist_ok=True)
        flag.touch()
        job = self.job(plan_id)
        return job is not None and job.future.cancel()

    def _forget_finished(self, keep: int = 1000) -> None:
        if len(self._jobs) <= keep:
            return
        for plan_id in [p for p, j in self._jobs.items() if j.future.done()][:len(self._jobs)
                                                                               - keep]:
            del self._jobs[plan_id]

    def close(self) -> None:
        """Stop the pools: queued jobs are cancelled, running ones end with their
        processes (terminated, killed after 5 s), so no worker outlives the server."""
        stop_pool(self._plans)
        self._replans.close()
        self.events.close()


def view_of_future(future: Future[str]) -> JobView:
    """The state (and failure) of an embedded job's future (ids left blank)."""
    if future.cancelled():
        return JobView("", "", CANCELLED)
    if not future.done():
        return JobView("", "", RUNNING if future.running() else PENDING)
    error = future.exception()
    if error is not None:
        return JobView("", "", FAILED, f"{type(error).__name__}: {error}")
    return JobView("", "", FINISHED)


LOG = logging.getLogger("rksp.runner")


def log_refinement(request: dict[str, Any], done: Future[str]) -> None:
    """Say what became of a re-plan's refinement (it has no caller waiting for it)."""
    where = f"plan {request.get('plan_id')} version {request.get('version')}"
    if done.cancelled():
        LOG.warning("re-plan refinement of %s: cancelled", where)
    elif done.exception() is not None:
        LOG.error("re-plan refinement of %s failed: %r", where, done.exception())
    elif done.result() == "STORED":
        LOG.info("re-plan refinement of %s: stored as the next version", where)
    else:
        LOG.warning("re-plan refinement of %s: not stored (%s)", where, done.result())
