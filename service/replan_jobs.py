"""What the worker processes run for ``POST /replan``: the repair, then its refinement.

- :func:`run_replan` (the re-planning process: latency decides): LRK on the
  version the request names, *without* the NPO refinement of the new section,
  from the vehicle's measured state when the request gives one; the repaired
  plan is stored as the next version by compare-and-set (of two concurrent
  re-plans of one version exactly one wins) and answered at once.  The
  server's own refinement of the named version gives way: a re-plan of
  version v is taken when the latest is the refinement of v (the vehicle has
  not taken it up yet and flies v), and stored after it.
- :func:`run_replan_refinement` (a planning worker, after the answer): the
  same re-plan with the section refined by NPO; stored as the version after
  the repaired one, if that is still the latest (a vehicle that re-planned
  again meanwhile keeps its newer plan).

Each process keeps the re-planners of its recent problems warm (their
section builders and solvers are built once), keyed by the problem (the
scenario and the options that shape it, ``PROBLEM_OPTIONS``), so vehicles
flying the same map share one whatever their plans' seeds and budgets.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rksp.planner.core.deadline import Deadline
from rksp.planner.core.outcome import Rejection, ReplanStatus
from rksp.planner.lrk.measured import replan_from_measured
from rksp.planner.lrk.replanner import Replanner
from rksp.planner.lrk.update import ReplanMethod, ReplanResult
from rksp.service.convert import (
    changes_json,
    measured_state,
    obstacle_update,
    replan_answer,
)
from rksp.service.jobs import _WORKER, JobError, _store, problem_from
from rksp.service.store import PlanRecord
from rksp.service.wire_json import encode
from rksp_client.types import ReplanRequest

#: re-planners a worker keeps warm, most recently used first
WARM_PROBLEMS = 8
#: bytes of an answer above which it goes to the API process as a file (a pipe's
#: capacity: one write and one read of the pool's pipe below it)
HANDOFF_BYTES = 64 * 1024


@dataclass(frozen=True)
class ReplanReply:
    """What the re-planning process hands the API process: the outcome, whether a
    refinement should follow, and the answer's JSON body (a
    :class:`~rksp_client.types.ReplanResponse`), serialised here once, so the API
    process neither unpickles nor re-encodes thousands of samples on its event loop.
    A large body travels as a file of the pool's hand-off directory (``body_file``;
    :mod:`rksp.service.pools`), which :meth:`received` reads and deletes."""

    status: str
    refinement_follows: bool
    body: bytes
    #: the version the answer names (the repaired plan's, when one was stored)
    version: int = 0
    body_file: str | None = None
    #: s since the epoch (``time.time()``) when the process began the call and when its
    #: reply was ready (for the answer's ``Server-Timing``)
    began_s: float = 0.0
    ended_s: float = 0.0

    def received(self) -> ReplanReply:
        """This reply with its body in hand (its file read and deleted)."""
        if self.body_file is None:
            return self
        path = Path(self.body_file)
        try:
            body = path.read_bytes()
        finally:
            path.unlink(missing_ok=True)
        return dataclasses.replace(self, body=body, body_file=None)


def _handed_off(reply: ReplanReply) -> ReplanReply:
    """``reply`` with a body over ``HANDOFF_BYTES`` written to this process's hand-off
    directory, if it has one."""
    if _WORKER.handoff is None or len(reply.body) <= HANDOFF_BYTES:
        return reply
    path = _WORKER.handoff / f"{uuid.uuid4().hex}.json"
    path.write_bytes(reply.body)
    return dataclasses.replace(reply, body=b"", body_file=str(path))


#: the plan options that shape the problem a re-planner solves (RKP's seed, the budget, the
#: wait and whether the plan was refined do not: LRK's trees have a seed of their own)
PROBLEM_OPTIONS = ("objective", "speed", "arrive_by_s")


def _problem_key(record: PlanRecord, refine: bool) -> str:
    shaping = {name: record.options.get(name) for name in PROBLEM_OPTIONS}
    text = json.dumps([record.scenario, shaping, refine], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def replanner_for(record: PlanRecord, budget_s: float, refine: bool) -> Replanner:
    """The warm re-planner of a session's problem (the problem built and the re-planner
    made on first use; ``JobError`` when the stored scenario is no longer a problem)."""
    key = _problem_key(record, refine)
    cached = _WORKER.replanners.get(key)
    if cached is not None:
        _WORKER.replanners.move_to_end(key)
        cached.budget = budget_s
        return cached
    problem = problem_from(record.scenario, record.options)
    if isinstance(problem, Rejection):
        raise JobError("INVALID_REQUEST", problem.message, "plan_id")
    replanner = Replanner(problem, budget=budget_s, refine=refine)
    _WORKER.replanners[key] = replanner
    while len(_WORKER.replanners) > WARM_PROBLEMS:
        _WORKER.replanners.popitem(last=False)
    return replanner


def _refines(record: PlanRecord, version: int) -> bool:
    """``record`` is the server's own refinement of ``version`` (the version after it,
    stored by :func:`run_replan_refinement`), not a re-plan anybody asked for."""
    replan = record.stats.get("replan") if isinstance(record.stats, dict) else None
    return (record.version == version + 1 and isinstance(replan, dict)
            and replan.get("refines_version") == version)


def _latest(owner: str, call: ReplanRequest) -> tuple[PlanRecord, int]:
    """The stored version ``call`` names and the latest version: they are one, or the
    latest is the server's refinement of the named one (a vehicle that re-plans before
    it has taken up a refinement re-plans what it flies; the refinement gives way).
    ``JobError`` when the plan is unknown or the version stale."""
    record = _store().get(call.plan_id)
    if record is None or record.owner != owner:
        raise JobError("NOT_FOUND", f"no plan {call.plan_id!r}", "plan_id")
    if record.version == call.version:
        return record, record.version
    named = _store().get(call.plan_id, call.version) if _refines(record, call.version) \
        else None
    if named is None:
        raise JobError("VERSION_CONFLICT", f"version {call.version} is stale: the plan is at"
                       f" version {record.version}", "version")
    return named, record.version


def _store_repaired(call: ReplanRequest, latest: int, new: PlanRecord) -> PlanRecord:
    """Store ``new`` as the version after ``latest`` by compare-and-set, giving way to
    no refinement that lands meanwhile (see :func:`_latest`): the record stored, or
    ``JobError`` (``VERSION_CONFLICT``) when another re-plan won."""
    store = _store()
    stored = dataclasses.replace(new, version=latest + 1)
    if store.compare_and_set(call.plan_id, latest, stored):
        return stored
    newer = store.get(call.plan_id)
    if newer is not None and _refines(newer, latest):
        stored = dataclasses.replace(new, version=latest + 2)
        if store.compare_and_set(call.plan_id, latest + 1, stored):
            return stored
    raise JobError("VERSION_CONFLICT", f"version {call.version} was re-planned by another"
                   " call meanwhile", "version")


def _replan(call: ReplanRequest, record: PlanRecord, budget_s: float,
            refine: bool) -> ReplanResult:
    """LRK's answer to ``call`` on the stored version ``record`` (``JobError`` when it
    cannot be re-planned)."""
    if len(record.t) < 2:
        raise JobError("INVALID_REQUEST", f"plan {call.plan_id!r} has no trajectory to"
                       f" re-plan ({record.status})", "plan_id")
    replanner = replanner_for(record, budget_s, refine)
    update = obstacle_update(call, record.updates,
                             [ob.id for ob in replanner.problem.scenario.obstacles])
    if isinstance(update, Rejection):
        raise JobError("INVALID_REQUEST", update.reason, update.field)
    measured, deadline = measured_state(call), Deadline.after(budget_s)
    if measured is None:
        return replanner.replan(record.trajectory, call.version, call.t, update, deadline)
    return replan_from_measured(replanner, record.trajectory, call.version, call.t, update,
                                measured, deadline)


def _new_version(record: PlanRecord, call: ReplanRequest, result: ReplanResult,
                 version: int, stats: dict[str, Any]) -> PlanRecord:
    tr = result.trajectory
    return PlanRecord(
        plan_id=call.plan_id, owner=record.owner, version=version, status=record.status,
        refinement=record.refinement, message=f"{result.status.value} at t={call.t:g} s",
        t=tr.t, states=tr.states, controls=tr.controls, velocity_water=tr.velocity_water,
        waypoints=[], stats={**record.stats, "replan": stats}, scenario=record.scenario,
        options=record.options, updates=[*record.updates, changes_json(call)],
        created_s=record.created_s, updated_s=time.time())


def run_replan(owner: str, request: dict[str, Any], budget_s: float) -> ReplanReply:
    """Re-plan the version ``request`` names without refining the new section (see the
    module docstring): the reply with the wire's re-plan response (the plan from the
    re-planning start on) and whether a refinement should follow; or ``JobError``
    (``NOT_FOUND``, ``VERSION_CONFLICT``, ``INVALID_REQUEST``).  The answer's
    ``stats.worker_ms`` is this process's time for the call up to the answer's
    encoding (the stored version, LRK, the answer, the store's compare-and-set)."""
    began, started = time.time(), time.perf_counter()
    call = ReplanRequest.model_validate(request)
    record, latest = _latest(owner, call)
    result = _replan(call, record, budget_s, refine=False)
    answer = replan_answer(call.plan_id, result, call.t)
    if result.status is not ReplanStatus.STILL_VALID:
        new = _new_version(record, call, result, latest + 1, answer["stats"])
        answer["version"] = _store_repaired(call, latest, new).version
    follows = (result.status is ReplanStatus.REPLANNED
               and result.method is not ReplanMethod.TRACK_BACK   # no new section
               and bool(record.options.get("refine", True)))
    stats = {**answer["stats"], "worker_ms": round(1000.0 * (time.perf_counter() - started), 2)}
    body = encode({**answer, "stats": stats, "refinement_follows": follows})
    reply = _handed_off(ReplanReply(result.status.value, follows, body, int(answer["version"]),
                                    began_s=began))
    return dataclasses.replace(reply, ended_s=time.time())


def run_replan_refinement(owner: str, request: dict[str, Any], budget_s: float,
                          repaired: int | None = None) -> str:
    """Re-plan ``request`` again on the version it named, now with the new section refined
    by NPO, and store that as the version after the repaired one (``repaired``; by
    default the one after the named version) if the repaired one is still the latest;
    what became of it (``STORED``, ``SUPERSEDED``, or the outcome that kept it from
    being stored)."""
    call = ReplanRequest.model_validate(request)
    record = _store().get(call.plan_id, call.version)
    repaired = repaired or call.version + 1
    if record is None or record.owner != owner \
            or _store().latest_version(call.plan_id) != repaired:
        return "SUPERSEDED"
    try:
        result = _replan(call, record, budget_s, refine=True)
    except JobError as err:
        return err.code
    refinement = result.stats.refinement
    if result.status is not ReplanStatus.REPLANNED or refinement is None \
            or not refinement.status.is_refined:
        return ("NOTHING_TO_REFINE" if refinement is None and result.status is
                ReplanStatus.REPLANNED else result.status.value if refinement is None
                else refinement.status.value)
    answer = replan_answer(call.plan_id, result, call.t)
    new = _new_version(record, call, result, repaired + 1,
                       {**answer["stats"], "refines_version": repaired})
    return "STORED" if _store().compare_and_set(call.plan_id, repaired, new) else "SUPERSEDED"
