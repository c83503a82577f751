"""Worker process pools: how they start and stop, and the re-planning pool's hand-off.

Both runners (:mod:`rksp.service.runner`, :mod:`rksp.service.runner_rq`) keep a
pool of warm re-planning processes next to the API (latency decides where
re-plans run).  A re-plan's answer is 1-2 MB of JSON; from the end of its
encoding to the route's wake-up it took 10-16 ms through the pool's result
pipe, 8-9 ms through a file in memory (timestamps in both processes, one
vehicle; a pipe carries 64 kB at a time).  So :class:`ReplanPool` gives its processes a
directory of its own (in ``/dev/shm`` where there is one, else in the data
directory), a process writes a large answer there
(:func:`rksp.service.replan_jobs.run_replan`), and the pool's manager
thread reads and deletes it as the job ends, before the API's future sees
the answer: no file outlives its answer, and the directory goes with the pool.
"""

from __future__ import annotations

import multiprocessing
import shutil
import tempfile
from concurrent.futures import Future, InvalidStateError, ProcessPoolExecutor
from pathlib import Path
from typing import Any

from rksp.service import jobs, replan_jobs
from rksp.service.settings import Settings

#: where the hand-off files go when the machine has a memory file system
MEMORY_DIR = Path("/dev/shm")


def worker_pool(settings: Settings, size: int, events: Any = None,
                node_counts: tuple[int, ...] = (), nice: int = 0,
                handoff: Path | None = None, auto_checkpoint: bool = True,
                warm_replans: bool = False, idle: bool = False) -> ProcessPoolExecutor:
    """``size`` spawned worker processes, each opening the store and warming up
    (:func:`rksp.service.jobs.init_worker`: the model, and the whole-plan solvers of
    ``node_counts`` intervals), ``nice`` steps nicer than the server (``idle``: under the
    ``SCHED_IDLE`` policy, :func:`rksp.service.jobs.idle_policy`); ``events``: their
    progress queue; ``handoff``: where they leave large answers; ``auto_checkpoint``:
    whether their commits checkpoint the embedded store; ``warm_replans``: whether each
    flies a re-plan as it warms up (a re-planning process)."""
    context = multiprocessing.get_context("spawn")
    init_args = (str(settings.data_dir), settings.redis_url, settings.session_ttl_s, events,
                 node_counts, nice, None if handoff is None else str(handoff),
                 auto_checkpoint, warm_replans, idle)
    return ProcessPoolExecutor(size, mp_context=context, initializer=jobs.init_worker,
                               initargs=init_args)


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """Stop a pool: queued jobs are cancelled, running ones end with their processes
    (terminated, killed after 5 s), so no worker outlives the server."""
    # the executor's own processes (its documented shutdown leaves busy ones running)
    processes = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(timeout=5.0)
        if process.is_alive():
            process.kill()


def _handoff_parent(settings: Settings) -> Path:
    if MEMORY_DIR.is_dir() and shutil.disk_usage(MEMORY_DIR).free > 64 * 2**20:
        return MEMORY_DIR
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    return settings.data_dir


class ReplanPool:
    """``settings.replan_workers`` warm re-planning processes and their hand-off directory
    (see the module docstring)."""

    def __init__(self, settings: Settings, events: Any = None) -> None:
        self.size = settings.replan_workers
        self.handoff = Path(tempfile.mkdtemp(prefix="rksp-replies-",
                                             dir=_handoff_parent(settings)))
        # a re-plan's commit never copies the log into the database file: the others do
        self._pool = worker_pool(settings, self.size, events, handoff=self.handoff,
                                 auto_checkpoint=False, warm_replans=True)

    def warm(self) -> list[Future[float | None]]:
        """Start every process; the futures of their warm-up times (s)."""
        return [self._pool.submit(jobs.worker_warm_s) for _ in range(self.size)]

    def replan(self, owner: str, request: dict[str, Any],
               budget_s: float) -> Future[replan_jobs.ReplanReply]:
        """Run :func:`rksp.service.replan_jobs.run_replan` in a process: the future of its
        reply with the answer's body in hand (it raises the job's ``JobError``)."""
        job = self._pool.submit(replan_jobs.run_replan, owner, request, budget_s)
        answer: Future[replan_jobs.ReplanReply] = Future()

        def received(done: Future[replan_jobs.ReplanReply]) -> None:
            try:
                reply = done.result().received()     # the file is read and gone here
            except BaseException as error:
                _settle(answer, error=error)
            else:
                _settle(answer, reply=reply)

        job.add_done_callback(received)
        # a caller that gives up before the job starts withdraws it
        answer.add_done_callback(lambda mine: job.cancel() if mine.cancelled() else None)
        return answer

    def close(self) -> None:
        """Stop the processes (:func:`stop_pool`) and remove the hand-off directory."""
        stop_pool(self._pool)
        shutil.rmtree(self.handoff, ignore_errors=True)


def _settle(answer: Future[replan_jobs.ReplanReply], reply: replan_jobs.ReplanReply | None = None,
            error: BaseException | None = None) -> None:
    """Give ``answer`` its reply or error, unless its caller has given up on it."""
    try:
        if error is not None:
            answer.set_exception(error)
        elif reply is not None:
            answer.set_result(reply)
    except InvalidStateError:
        pass                 # cancelled meanwhile (the client went away): nobody waits
