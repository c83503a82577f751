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
import uuid
from collections.abc import AsyncIterator
from concurrent.futures import Future
from typing import Annotated, Any

from fastapi import APIRouter, Header, Query
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse, PlainTextResponse, Response, StreamingResponse

from rksp.service.app import Owner, ServiceState, State
from rksp.service.convert import scenario_dict
from rksp.service.errors import ApiError
from rksp.service.jobs import JobError, cancelled_record
from rksp.service.runner import Job, QueueFullError
from rksp.service.store import PlanRecord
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
JOB_ERRORS = {"NOT_FOUND": 404, "VERSION_CONFLICT": 409, "INVALID_REQUEST": 422,
              "UNAUTHORIZED": 401}


def plan_body(record: PlanRecord) -> dict[str, Any]:
    """A stored version as the wire's :class:`Plan`."""
    return {"plan_id": record.plan_id, "version": record.version, "status": record.status,
            "refinement": record.refinement, "message": record.message,
            "trajectory": record.trajectory.to_samples(), "waypoints": record.waypoints,
            "stats": record.stats}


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
                    owner: Owner) -> JSONResponse:
    """Plan a scenario (the shared format plus ``options``); see the module docstring."""
    plan_id = uuid.uuid4().hex
    options = body.options.model_dump()
    try:
        job = state.runner.submit_plan(plan_id, owner, scenario_dict(body), options)
        job.future.add_done_callback(lambda done: _count_plan(state, done))
    except QueueFullError as err:
        raise ApiError(503, "OVERLOADED", str(err),
                       headers={"Retry-After": str(err.retry_after_s)}) from None
    try:
        await asyncio.wait_for(asyncio.shield(asyncio.wrap_future(job.future)),
                               timeout=body.options.wait_s)
    except TimeoutError:
        return _accepted(plan_id, "RUNNING" if job.future.running() else "PENDING", 1)
    record = await _record(state, plan_id, owner)
    if record is None:
        raise ApiError(500, "INTERNAL", "the plan finished but its record is missing")
    return JSONResponse(plan_body(record), headers={"X-Plan-State": "done"})


def _failure(job: Job) -> str | None:
    """Why a finished job raised (its exception's text), or None."""
    if not job.future.done() or job.future.cancelled():
        return None
    error = job.future.exception()
    return None if error is None else f"{type(error).__name__}: {error}"


def _count_plan(state: ServiceState, done: Future[str]) -> None:
    """Count a finished plan job by its final status (a crashed one as ``FAILED``)."""
    status = "CANCELLED" if done.cancelled() else (
        "FAILED" if done.exception() is not None else done.result())
    state.metrics.plans.labels(status).inc()


@router.get("/plans/{plan_id}", response_model=Plan, responses={
    202: {"model": PlanAccepted}, **ERRORS})
async def get_plan(plan_id: str, state: State, owner: Owner,
                   version: Annotated[int | None, Query(ge=1, le=2**63 - 1)] = None
                   ) -> JSONResponse:
    """A version of a plan (default the latest)."""
    record = await _record(state, plan_id, owner, version)
    job = state.runner.job(plan_id)
    running = job is not None and job.owner == owner and not job.future.done()
    if record is None:
        if running and version is None and job is not None:
            return _accepted(plan_id, "RUNNING" if job.future.running() else "PENDING", 1)
        failure = _failure(job) if job is not None and job.owner == owner else None
        if failure is not None:
            raise ApiError(500, "INTERNAL", f"the planning job of {plan_id!r} failed and"
                           f" stored no plan: {failure}", "plan_id")
        what = f"version {version} of plan" if version is not None else "plan"
        raise ApiError(404, "NOT_FOUND", f"no {what} {plan_id!r}", "plan_id")
    return JSONResponse(plan_body(record),
                        headers={"X-Plan-State": "running" if running else "done"})


def _owned_job(state: ServiceState, plan_id: str, owner: str) -> Job | None:
    job = state.runner.job(plan_id)
    return job if job is not None and job.owner == owner else None


@router.delete("/plans/{plan_id}", status_code=202, responses=ERRORS)
async def delete_plan(plan_id: str, state: State, owner: Owner) -> Response:
    """Cancel a plan still in work (202: the worker stops, the plan reports
    ``CANCELLED``), or delete a finished plan's session (204)."""
    job = _owned_job(state, plan_id, owner)
    if job is not None and not job.future.done():
        if state.runner.cancel(plan_id):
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
    job = _owned_job(state, plan_id, owner)
    if job is None:
        record = await _record(state, plan_id, owner)
        if record is None:
            raise ApiError(404, "NOT_FOUND", f"no plan {plan_id!r}", "plan_id")
        history = state.runner.events.events(plan_id) or [
            {"event": "done", "status": record.status, "version": record.version}]
        return StreamingResponse(_sse(_replay(history, last_event_id)),
                                 media_type="text/event-stream")
    return StreamingResponse(_sse(state.runner.events.stream(plan_id, last_event_id)),
                             media_type="text/event-stream")


async def _replay(history: list[dict[str, Any]], after: int
                  ) -> AsyncIterator[tuple[int, dict[str, Any]] | None]:
    for index in range(max(after + 1, 0), len(history)):
        yield index, history[index]


async def _sse(events: AsyncIterator[tuple[int, dict[str, Any]] | None]) -> AsyncIterator[str]:
    async for item in events:
        if item is None:
            yield ": keep-alive\n\n"
        else:
            index, event = item
            yield f"id: {index}\nevent: {event['event']}\ndata: {json.dumps(event)}\n\n"


@router.post("/replan", response_model=ReplanResponse, responses=ERRORS)
async def post_replan(body: ReplanRequest, state: State,
                      owner: Owner) -> JSONResponse:
    """Re-plan a version of a plan around new obstacles; see the module docstring."""
    future = state.runner.submit_replan(owner, body.model_dump(), state.settings.replan_budget_s)
    try:
        answer = await asyncio.wrap_future(future)
    except JobError as err:
        raise ApiError(JOB_ERRORS.get(err.code, 422), err.code, err.message, err.field) from None
    state.metrics.replans.labels(answer["status"]).inc()
    return JSONResponse(answer)


@router.get("/livez")
async def livez() -> dict[str, str]:
    """The process answers."""
    return {"status": "ok"}


@router.get("/readyz")
async def readyz(state: State) -> JSONResponse:
    """The store answers and the workers are warm."""
    store_ok = await run_in_threadpool(state.store.ping)
    ready = store_ok and bool(state.warm_up_s)
    return JSONResponse({"status": "ready" if ready else "not ready", "store": store_ok,
                         "workers_warm_s": [round(w, 3) for w in state.warm_up_s]},
                        status_code=200 if ready else 503)


@router.get("/metrics", response_class=PlainTextResponse)
async def metrics(state: State) -> Response:
    """Prometheus text format (:mod:`rksp.service.metrics`)."""
    body = state.metrics.text(state.runner.queue_depth, state.warm_up_s)
    return Response(body, media_type="text/plain; version=0.0.4; charset=utf-8")
