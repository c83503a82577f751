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
"""

from __future__ import annotations

import math
import multiprocessing
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

from rksp.service import jobs
from rksp.service.events import EventHub, cancel_flag
from rksp.service.settings import Settings


class QueueFullError(Exception):
    """The planning queue is full; retry after ``retry_after_s`` s."""

    def __init__(self, retry_after_s: int) -> None:
        super().__init__(f"the planning queue is full; retry after {retry_after_s} s")
        self.retry_after_s = retry_after_s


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

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        context = multiprocessing.get_context("spawn")
        queue = context.Queue()
        self.events = EventHub(queue)
        init_args = (str(settings.data_dir), settings.redis_url, settings.session_ttl_s, queue)
        self._plans = ProcessPoolExecutor(settings.workers, mp_context=context,
                                          initializer=jobs.init_worker, initargs=init_args)
        self._replans = ProcessPoolExecutor(1, mp_context=context,
                                            initializer=jobs.init_worker, initargs=init_args)
        self._jobs: dict[str, Job] = {}
        self._lock = threading.Lock()
        self.started_s = time.time()

    def warm(self) -> list[float]:
        """Start every worker process and wait for its warm-up; their warm-up times (s)."""
        futures = [self._plans.submit(jobs.worker_warm_s) for _ in range(self.settings.workers)]
        futures.append(self._replans.submit(jobs.worker_warm_s))
        return [f.result() or 0.0 for f in futures]

    def queue_depth(self) -> int:
        """Plans waiting or running."""
        with self._lock:
            return sum(not job.future.done() for job in self._jobs.values())

    def submit_plan(self, plan_id: str, owner: str, scenario: dict[str, Any],
                    options: dict[str, Any]) -> Job:
        """Queue a plan (``QueueFullError`` when ``queue_limit`` plans are in flight)."""
        budget = min(float(options.get("time_budget_s", 30.0)), self.settings.max_budget_s)
        with self._lock:
            busy = [j for j in self._jobs.values() if not j.future.done()]
            if len(busy) >= self.settings.queue_limit:
                raise QueueFullError(self._soonest_end(busy))
            future = self._plans.submit(jobs.run_plan, plan_id, owner, scenario, options,
                                        budget)
            job = Job(plan_id, owner, future, time.time(), budget)
            self._jobs[plan_id] = job
            self._forget_finished()
        return job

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

    def submit_replan(self, owner: str, request: dict[str, Any],
                      budget_s: float) -> Future[dict[str, Any]]:
        """Run a re-plan in the re-planning worker: the future of its answer (which
        raises the job's :class:`rksp.service.jobs.JobError`)."""
        return self._replans.submit(jobs.run_replan, owner, request, budget_s)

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
        for pool in (self._plans, self._replans):
            # the executor's own processes (its documented shutdown leaves busy ones running)
            processes = list(getattr(pool, "_processes", {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for process in processes:
                process.terminate()
            for process in processes:
                process.join(timeout=5.0)
                if process.is_alive():
                    process.kill()
        self.events.close()
