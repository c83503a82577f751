"""The service's endpoints: thin handlers over the store and the runner.

- ``POST /plan``: queue the plan; 200 with the plan if it is done within the
  request's ``wait_s``, else 202 with ``Location: /plans/{id}`` and
  ``Retry-After``;
- ``GET /plans/{id}[?version=N]``: a stored version (default the latest; 202
  while no version exists yet), with ``X-Plan-State: running|done``;
- ``DELETE /plans/{id}``: cancel a plan in work (202), or delete a finished one (204);
- ``GET /plans/{id}/events``: its progress as server-sent events;
- ``POST /replan``: LRK on the named version; 409 ``VERSION_CONFLICT`` when it
  is not the latest;
- ``GET /livez``, ``GET /readyz``, ``GET /metrics``.
"""

from __future__ import annotations

import asyncio
import json
import time
import uuid
from collections.abc import AsyncIterator
from typing import Annotated, Any

from fastapi import APIRouter, Header, Query
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse, PlainTextResponse, Response, StreamingResponse
from starlette.background import BackgroundTask

from rksp.service.app import Owner, ServiceState, State
from rksp.service.convert import scenario_dict
from rksp.service.errors import ApiError
from rksp.service.jobs import JobError, cancelled_record
from rksp.service.runner import JobView, QueueFullError
from rksp.service.store import PlanRecord
from rksp.service.wire_json import encode, finite_samples
from rksp_client.types import (
    ErrorBody,
    Plan,
    PlanAccepted,
    PlanRequest,
    ReplanRequest,
    ReplanResponse,
)

router = APIRouter()
ERRORS: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorBody} for code in (401, 404, 409, 413, 422, 503)}
REFINE_BUDGET_S = 10.0   # s of wall time for a re-plan's refinement (after its answer)
JOB_ERRORS = {"NOT_FOUND": 404, "VERSION_CONFLICT": 409, "INVALID_REQUEST": 422,
              "UNAUTHORIZED": 401}


def plan_body(record: PlanRecord) -> dict[str, Any]:
    """A stored version as the wire's :class:`Plan`."""
    return {"plan_id": record.plan_id, "version": record.version, "status": record.status,
            "refinement": record.refinement, "message": record.message,
            "trajectory": finite_samples(record.trajectory, f"plan {record.plan_id!r}"),
            "waypoints": record.waypoints,
            "stats": record.stats}


async def _plan_response(record: PlanRecord, plan_state: str) -> Response:
    """A stored version as the response of a :class:`Plan`, its thousands of samples
    converted and encoded in a thread, not on the event loop (which other requests,
    re-plans among them, wait for meanwhile)."""
    body = await run_in_threadpool(lambda: encode(plan_body(record)))
    return Response(body, media_type="application/json",
                    headers={"X-Plan-State": plan_state})


async def _record(state: ServiceState, plan_id: str, owner: str,
                  version: int | None = None) -> PlanRecord | None:
    record = await run_in_threadpool(state.store.get, plan_id, version)
    if record is not None and record.owner != owner:
        return None          # another key's plan is not there for this caller
    return record


def _accepted(plan_id: str, status: str, retry_after: int) -> JSONResponse:
    location = f"/plans/{plan_id}"
    body = PlanAccepted.model_validate({"plan_id": plan_id, "status": status,
                                        "location": location})
    return JSONResponse(body.model_dump(), status_code=202,
                        headers={"Location": location, "Retry-After": str(retry_after),
                                 "X-Plan-State": "running"})


@router.post("/plan", response_model=Plan, status_code=200, responses={
    202: {"model": PlanAccepted}, **ERRORS})
async def post_plan(body: PlanRequest, state: State,
                    owner: Owner) -> Response:
    """Plan a scenario (the shared format plus ``options``); see the module docstring."""
    plan_id = uuid.uuid4().hex
    options = body.options.model_dump()
    try:
        await run_in_threadpool(state.runner.submit_plan, plan_id, owner,
                                scenario_dict(body), options)
    except QueueFullError as err:
        raise ApiError(503, "OVERLOADED", str(err),
                       headers={"Retry-After": str(err.retry_after_s)}) from None
    done = await state.runner.wait(plan_id, body.options.wait_s)
    view = await run_in_threadpool(state.runner.view, plan_id)
    if not done and view is not None and view.active:   # (it may have ended just now)
        return _accepted(plan_id, view.state, 1)
    record = await _record(state, plan_id, owner)
    if record is None:
        failure = view.failure if view is not None else None
        raise ApiError(500, "INTERNAL", f"the planning job of {plan_id!r} ended without"
                       f" storing a plan: {failure or 'no reason known'}", "plan_id")
    return await _plan_response(record, "done")


async def _owned_view(state: ServiceState, plan_id: str, owner: str) -> JobView | None:
    view = await run_in_threadpool(state.runner.view, plan_id)
    return view if view is not None and view.owner == owner else None


@router.get("/plans/{plan_id}", response_model=Plan, responses={
    202: {"model": PlanAccepted}, **ERRORS})
async def get_plan(plan_id: str, state: State, owner: Owner,
                   version: Annotated[int | None, Query(ge=1, le=2**63 - 1)] = None
                   ) -> Response:
    """A version of a plan (default the latest)."""
    record = await _record(state, plan_id, owner, version)
    view = await _owned_view(state, plan_id, owner)
    running = view is not None and view.active
    if record is None:
        if running and version is None and view is not None:
            return _accepted(plan_id, view.state, 1)
        if view is not None and view.state == "FAILED":
            raise ApiError(500, "INTERNAL", f"the planning job of {plan_id!r} failed and"
                           f" stored no plan: {view.failure}", "plan_id")
        what = f"version {version} of plan" if version is not None else "plan"
        raise ApiError(404, "NOT_FOUND", f"no {what} {plan_id!r}", "plan_id")
    return await _plan_response(record, "running" if running else "done")


@router.delete("/plans/{plan_id}", status_code=202, responses=ERRORS)
async def delete_plan(plan_id: str, state: State, owner: Owner) -> Response:
    """Cancel a plan still in work (202: the worker stops, the plan reports
    ``CANCELLED``), or delete a finished plan's session (204)."""
    view = await _owned_view(state, plan_id, owner)
    if view is not None and view.active:
        if await run_in_threadpool(state.runner.cancel, plan_id):
            # it had not started: nothing runs, so the cancelled plan is recorded here
            await run_in_threadpool(state.store.create, cancelled_record(plan_id, owner))
            state.runner.events.publish(plan_id, {"event": "done", "status": "CANCELLED",
                                                  "version": 1})
        return JSONResponse({"plan_id": plan_id, "status": "CANCELLED"}, status_code=202)
    if await _record(state, plan_id, owner) is None:
        raise ApiError(404, "NOT_FOUND", f"no plan {plan_id!r}", "plan_id")
    await run_in_threadpool(state.store.delete, plan_id)
    return Response(status_code=204)


@router.get("/plans/{plan_id}/events", responses=ERRORS,
            response_class=StreamingResponse)
async def plan_events(plan_id: str, state: State, owner: Owner,
                      last_event_id: Annotated[int, Header(ge=-1)] = -1) -> StreamingResponse:
    """Server-sent events of a plan's progress (:mod:`rksp.service.events`): past ones
    first (after ``Last-Event-ID``), until ``done``."""
    view = await _owned_view(state, plan_id, owner)
    if view is None or not view.active:
        record = await _record(state, plan_id, owner)
        if record is None and view is None:
            raise ApiError(404, "NOT_FOUND", f"no plan {plan_id!r}", "plan_id")
        history = await run_in_threadpool(state.runner.events.indexed, plan_id)
        if not any(event.get("event") == "done" for _, event in history):
            # events long dropped, or a job that died: end the stream with what is known
            history.append((history[-1][0] + 1 if history else 0, _final_event(record, view)))
        return StreamingResponse(_sse(_replay(history, last_event_id)),
                                 media_type="text/event-stream")
    return StreamingResponse(_sse(state.runner.events.stream(plan_id, last_event_id)),
                             media_type="text/event-stream")


def _final_event(record: PlanRecord | None, view: JobView | None) -> dict[str, Any]:
    if record is not None:
        return {"event": "done", "status": record.status, "version": record.version}
    return {"event": "done", "status": "FAILED",
            "message": view.failure if view is not None else None}


async def _replay(history: list[tuple[int, dict[str, Any]]], after: int
                  ) -> AsyncIterator[tuple[int, dict[str, Any]] | None]:
    for index, event in history:
        if index > after:
            yield index, event


async def _sse(events: AsyncIterator[tuple[int, dict[str, Any]] | None]) -> AsyncIterator[str]:
    async for item in events:
        if item is None:
            yield ": keep-alive\n\n"
        else:
            index, event = item
            yield f"id: {index}\nevent: {event['event']}\ndata: {json.dumps(event)}\n\n"


@router.post("/replan", response_model=ReplanResponse, responses=ERRORS)
async def post_replan(body: ReplanRequest, state: State,
                      owner: Owner) -> Response:
    """Re-plan a version of a plan around new obstacles; see the module docstring."""
    arrived = time.time()
    future = state.runner.submit_replan(owner, body.model_dump(), state.settings.replan_budget_s)
    try:
        reply = await asyncio.wrap_future(future)
    except JobError as err:
        raise ApiError(JOB_ERRORS.get(err.code, 422), err.code, err.message, err.field) from None
    timing = server_timing(arrived, reply.began_s, reply.ended_s, time.time())
    state.metrics.replans.labels(reply.status).inc()
    # the repaired plan is answered now; its refinement, queued once the answer is sent
    # (a thread's work with the scale-out runner, which queues through Redis), becomes
    # the next version
    refinement = BackgroundTask(state.runner.submit_replan_refinement, owner,
                                body.model_dump(),
                                max(REFINE_BUDGET_S, state.settings.replan_budget_s),
                                reply.version) if reply.refinement_follows else None
    return Response(reply.body, media_type="application/json", background=refinement,
                    headers={"Server-Timing": timing})


def server_timing(arrived: float, began: float, ended: float, answered: float) -> str:
    """A re-plan's ``Server-Timing`` header (ms; times in s since the epoch): from its
    arrival at the route to its start in a re-planning process (``queue``), the
    process's work up to its reply (``replan``: the stored version, LRK, the store's
    compare-and-set, the answer's encoding), and from there back to the route
    (``handback``: the reply's way through the pool and its hand-off file)."""
    parts = {"queue": began - arrived, "replan": ended - began, "handback": answered - ended}
    return ", ".join(f"{name};dur={1000.0 * max(value, 0.0):.1f}"
                     for name, value in parts.items())


@router.get("/livez")
async def livez() -> dict[str, str]:
    """The process answers."""
    return {"status": "ok"}


@router.get("/readyz")
async def readyz(state: State) -> JSONResponse:
    """The store answers, some planning worker is there, and the workers are warm."""
    store_ok = await run_in_threadpool(state.store.ping)
    workers = await run_in_threadpool(state.runner.planning_workers)
    ready = store_ok and workers > 0 and bool(state.warm_up_s)
    return JSONResponse({"status": "ready" if ready else "not ready", "store": store_ok,
                         "planning_workers": workers,
                         "workers_warm_s": [round(w, 3) for w in state.warm_up_s]},
                        status_code=200 if ready else 503)


@router.get("/metrics", response_class=PlainTextResponse)
async def metrics(state: State) -> Response:
    """Prometheus text format (:mod:`rksp.service.metrics`)."""
    body = state.metrics.text(state.runner.queue_depth, state.warm_up_s,
                              state.runner.refinements_in_flight)
    return Response(body, media_type="text/plain; version=0.0.4; charset=utf-8")
