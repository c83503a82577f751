"""What the planning worker processes run: whole plans and re-plans, against the store.

The API never plans on its event loop: it hands a job to a worker process
(:mod:`rksp.service.runner`), which opens its own connection to the session
store (:func:`init_worker`), warms the compiled model once (:func:`warm_up`),
and then, per job:

- :func:`run_plan`: RKP, then NPO, under the request's budget (capped by the
  server's); the first flyable RKP path is stored as version 1 as soon as it
  exists (the anytime answer), the refined plan as version 2 (only if no
  re-plan has made a newer version in between: compare-and-set);
- re-plans: :mod:`rksp.service.replan_jobs`.
"""

from __future__ import annotations

import dataclasses
import gc
import logging
import os
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.dynamics.tracking import warm_up_tracker
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.flyability import warm_up_flyability
from rksp.planner.core.outcome import Rejection
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario, parse_obstacle
from rksp.planner.core.trajectory import json_value
from rksp.planner.lrk.replanner import Replanner
from rksp.planner.lrk.section_refine import prepare as prepare_sections
from rksp.planner.lrk.update import ObstacleUpdate
from rksp.planner.npo.refine import warm_solvers
from rksp.planner.pipeline import PlanResult, plan
from rksp.planner.rkp.planner import RKPProgress, RKPSettings
from rksp.service.convert import problem_of, replan_answer
from rksp.service.events import cancel_flag, cancelled_check
from rksp.service.store import PlanRecord, SessionStore, open_store
from rksp.service.wire_json import encode
from rksp_client.types import PlanRequest

LOG = logging.getLogger("rksp.service.jobs")
#: s, the budget of the re-planning warm-up's plan (open-water: well under a second)
WARM_PLAN_S = 10.0


class JobError(Exception):
    """A job that cannot be done as asked: ``code`` (an error code of the wire types),
    ``message``, and the request ``field`` it concerns."""

    def __init__(self, code: str, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.code, self.message, self.field = code, message, field

    def __reduce__(self) -> tuple[type[JobError], tuple[str, str, str | None]]:
        # raised in a worker process, re-raised in the server: pickled with its fields
        return (JobError, (self.code, self.message, self.field))


def _flag_file_check(data_dir: Path) -> Callable[[str], Callable[[], bool]]:
    return lambda plan_id: cancelled_check(cancel_flag(data_dir, plan_id))


@dataclass
class WorkerState:
    """A worker process's store, progress sink, cancellation look-up and warm
    re-planners.

    ``events`` is where :func:`run_plan` puts ``(plan_id, event)`` (a process queue
    of the embedded runner, or :class:`rksp.service.events_redis.RedisEventSink`);
    ``cancelled(plan_id)`` gives the predicate a plan's deadline asks.
    """

    store: SessionStore | None = None
    replanners: OrderedDict[str, Replanner] = field(default_factory=OrderedDict)
    warm_s: float | None = None
    events: Any = None
    #: where a re-planning process leaves large answers (:mod:`rksp.service.pools`)
    handoff: Path | None = None
    cancelled: Callable[[str], Callable[[], bool]] = field(
        default_factory=lambda: _flag_file_check(Path(".")))


_WORKER = WorkerState()


def init_worker(data_dir: str, redis_url: str | None, ttl_s: float,
                events: Any = None, node_counts: tuple[int, ...] = (), nice: int = 0,
                handoff: str | None = None, auto_checkpoint: bool = True,
                warm_replans: bool = False, idle: bool = False) -> None:
    """Process initialiser of the pools: run ``nice`` steps nicer (``idle``: also under
    the ``SCHED_IDLE`` policy, :func:`idle_policy`), open the store, keep
    the progress queue, look for cancellation flags in ``data_dir``, leave large
    answers in ``handoff`` (a re-planning pool's), and warm the compiled model and the
    whole-plan solvers of ``node_counts`` shooting intervals; ``auto_checkpoint``: the
    embedded store's (off in the re-planning processes, :mod:`rksp.service.store_sqlite`);
    ``warm_replans``: fly a re-plan at warm-up (a re-planning process's)."""
    if nice:
        os.nice(nice)
    if idle:
        idle_policy()
    _WORKER.handoff = None if handoff is None else Path(handoff)
    _WORKER.store = open_store(Path(data_dir), redis_url, ttl_s,
                               auto_checkpoint=auto_checkpoint)
    _WORKER.events, _WORKER.cancelled = events, _flag_file_check(Path(data_dir))
    _WORKER.warm_s = warm_up(node_counts, replans=warm_replans)


def idle_policy() -> bool:
    """Put this process under Linux's ``SCHED_IDLE`` scheduling policy (a core only when
    no other process wants it); whether it could.  Where it cannot (another system, a
    sandbox that forbids it), a warning says so and the process keeps its niceness."""
    policy = getattr(os, "SCHED_IDLE", None)
    if policy is None or not hasattr(os, "sched_setscheduler"):
        LOG.warning("no SCHED_IDLE policy on this system: the planning workers run at"
                    " their niceness only")
        return False
    try:
        os.sched_setscheduler(0, policy, os.sched_param(0))
    except OSError as err:
        LOG.warning("SCHED_IDLE refused (%s): the planning workers run at their niceness"
                    " only", err)
        return False
    return True


def configure_worker(store: SessionStore, events: Any,
                     cancelled: Callable[[str], Callable[[], bool]]) -> None:
    """Set this process up as a scale-out worker (``rksp worker``) before it warms up."""
    _WORKER.store, _WORKER.events, _WORKER.cancelled = store, events, cancelled


def _emit(plan_id: str, event: dict[str, Any]) -> None:
    if _WORKER.events is not None:
        _WORKER.events.put((plan_id, event))


def warm_up(node_counts: tuple[int, ...] = (), replans: bool = False) -> float:
    """Load (compiling once per machine) the closed-loop step, its rollouts and the
    tracker and the flyability check's replay of the default vehicle, and build the
    whole-plan solvers (default vehicle, cruise) of ``node_counts`` shooting intervals
    and, with them, the solvers of the re-plans' sections (a planning worker's); with
    ``replans`` (a re-planning process's), fly one re-plan end to end
    (:func:`_warm_replanning`); then freeze what is loaded out of the garbage
    collector's passes (``gc.freeze``); the wall time it took (s)."""
    started = time.perf_counter()
    sim = ClosedLoopSimulator()
    x0 = np.zeros(12)
    x0[2], x0[6] = 10.0, sim.params.cruise_speed
    sim.rollout(sim.initial_state(x0), np.array([0.0, 10.0, sim.params.cruise_speed]), 10)
    warm_up_tracker(sim.params, sim.dt)
    if node_counts:
        problem = build_problem(builtin_scenario("open-water"))
        if isinstance(problem, PlanningProblem):
            warm_solvers(problem, node_counts)
            # the sections' solvers, which a re-plan's refinement runs in this process:
            # built at its first refinement, they took ~3 s of a core while re-plans ran
            prepare_sections(problem)
    warm_up_flyability(sim.params)
    if replans:
        _warm_replanning()
    # what was loaded to warm up stays: out of the collector's full passes, which would
    # otherwise walk it in the middle of a re-plan's answer (tens of ms)
    gc.collect()
    gc.freeze()
    return time.perf_counter() - started


def _warm_replanning() -> None:
    """One re-plan as a vehicle's first would run it, nothing stored: an RKP plan of the
    built-in ``open-water`` (seed 0, unrefined), a sphere dropped on it 150 s in, LRK's
    repair at t = 60 s and its answer's JSON.  A first re-plan in a process that has
    not flown one loads its line-of-sight rollouts and builds its first checkers and
    answer: 15-20 ms of LRK's time and as much of the rest on the service bench's first
    calls.  (A re-planner of its own: the warm re-planners are the requests' problems.)"""
    problem = build_problem(builtin_scenario("open-water"))
    if isinstance(problem, Rejection):
        raise RuntimeError(f"the built-in open-water scenario: {problem.message}")
    result = plan(problem, RKPSettings(seed=0), Deadline.after(WARM_PLAN_S), refine=False)
    if result.trajectory is None:
        LOG.warning("re-planning warm-up: no plan of open-water (%s); first re-plans run"
                    " cold", result.status.value)
        return
    tr = result.trajectory
    k = min(int(np.searchsorted(tr.t, 150.0)), len(tr.t) - 1)
    sphere = parse_obstacle({"id": "warm-up", "type": "sphere",
                             "center": tr.states[k, :3].tolist(), "radius": 10.0}, "add")
    replanned = Replanner(problem, budget=2.0, refine=False).replan(
        tr, 1, 60.0, ObstacleUpdate(static=(sphere,)))
    encode(replan_answer("warm-up", replanned, 60.0))


def worker_warm_s() -> float | None:
    """How long this worker's warm-up took (s; None before it ran)."""
    return _WORKER.warm_s


def _store() -> SessionStore:
    if _WORKER.store is None:
        raise RuntimeError("the worker's store is not open (init_worker did not run)")
    return _WORKER.store


def plan_record(plan_id: str, owner: str, version: int, result: PlanResult,
                scenario: dict[str, Any], options: dict[str, Any],
                updates: list[dict[str, Any]] | None = None) -> PlanRecord:
    """A planning result as a stored version."""
    trajectory = result.trajectory
    now = time.time()
    return PlanRecord(
        plan_id=plan_id, owner=owner, version=version, status=result.status.value,
        refinement=result.refinement.value, message=result.message,
        t=trajectory.t if trajectory is not None else np.zeros(0),
        states=trajectory.states if trajectory is not None else np.zeros((0, 12)),
        controls=trajectory.controls if trajectory is not None else np.zeros((0, 3)),
        velocity_water=None if trajectory is None else trajectory.velocity_water,
        waypoints=[] if result.waypoints is None else result.waypoints.to_list(),
        stats=json_value(result.stats), scenario=scenario,
        options=options, updates=updates or [], created_s=now, updated_s=now)


def rejected_record(plan_id: str, owner: str, rejection: Rejection,
                    scenario: dict[str, Any], options: dict[str, Any]) -> PlanRecord:
    """A request the planner rejected (``INVALID_*``), stored so ``GET`` shows why."""
    status = rejection.status.value if rejection.status is not None else "INVALID_PROBLEM"
    now = time.time()
    return PlanRecord(plan_id=plan_id, owner=owner, version=1, status=status,
                      refinement="NO_PATH", message=rejection.message, t=np.zeros(0),
                      states=np.zeros((0, 12)), controls=np.zeros((0, 3)),
                      velocity_water=None, stats={"field": rejection.field},
                      scenario=scenario, options=options, created_s=now, updated_s=now)


def cancelled_record(plan_id: str, owner: str) -> PlanRecord:
    """A plan withdrawn before any work on it started."""
    now = time.time()
    return PlanRecord(plan_id=plan_id, owner=owner, version=1, status="CANCELLED",
                      refinement="NO_PATH", message="cancelled before it started",
                      t=np.zeros(0), states=np.zeros((0, 12)), controls=np.zeros((0, 3)),
                      velocity_water=None, created_s=now, updated_s=now)


def problem_from(scenario: dict[str, Any], options: dict[str, Any]
                 ) -> PlanningProblem | Rejection:
    """The planning problem of a stored scenario and its options (objective, speed,
    arrival deadline), through the wire's own conversion."""
    return problem_of(PlanRequest.model_validate({**scenario, "options": options}))


def run_plan(plan_id: str, owner: str, scenario: dict[str, Any], options: dict[str, Any],
             budget_s: float) -> str:
    """Plan the scenario within ``budget_s`` s, storing the first path (version 1) and
    the refined plan (version 2), or the rejection, and telling the progress
    (:mod:`rksp.service.events`); the final status (``CANCELLED`` when withdrawn)."""
    store = _store()
    problem = problem_from(scenario, options)
    if isinstance(problem, Rejection):
        record = rejected_record(plan_id, owner, problem, scenario, options)
        if store.latest_version(plan_id) is None:
            store.create(record)
        _emit(plan_id, {"event": "done", "status": record.status, "version": 1})
        return record.status
    # a re-run of a job whose worker died may find that attempt's first path stored
    versions: list[int] = [1] if store.latest_version(plan_id) is not None else []

    def keep_first(result: PlanResult) -> None:
        if versions:
            return
        store.create(plan_record(plan_id, owner, 1, result, scenario, options))
        versions.append(1)
        _emit(plan_id, {"event": "first_path", "version": 1,
                        "duration_s": result.stats.duration_s,
                        "length_m": result.stats.path_length_m})

    def tell(growth: RKPProgress) -> None:
        _emit(plan_id, {"event": "progress", **dataclasses.asdict(growth),
                        "budget_s": budget_s})

    refine = bool(options.get("refine", True))
    deadline = Deadline.after(budget_s, _WORKER.cancelled(plan_id))
    result = plan(problem, RKPSettings(seed=int(options.get("seed", 0))), deadline,
                  refine=refine, on_first_path=keep_first if refine else None, progress=tell)
    record = plan_record(plan_id, owner, len(versions) + 1, result, scenario, options)
    status = record.status
    if deadline.was_cancelled:
        status = "CANCELLED"
        record = dataclasses.replace(record, status=status,
                                     message=f"cancelled ({result.message})")
    if versions:
        # a re-plan of the first path may have made version 2 already: then it stands
        stored = store.compare_and_set(plan_id, 1, record)
        if stored and not deadline.was_cancelled:
            _emit(plan_id, {"event": "refined", "version": 2,
                            "refinement": result.refinement.value})
    else:
        store.create(record)
    _emit(plan_id, {"event": "done", "status": status, "version": record.version})
    return status
