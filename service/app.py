"""The REST service: ``create_app(settings)`` builds the FastAPI application.

The app owns, for its lifetime (FastAPI's lifespan), a session store
connection (:func:`rksp.service.store.open_store`) and the embedded runner's
warm worker pools (:class:`rksp.service.runner.Runner`); the routers
(:mod:`rksp.service.routes`) reach them through dependencies, never through
module globals.  Every request gets an ``X-Request-ID``; a body over
``max_body_bytes`` is refused 413 before it is read.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, FastAPI, Request
from fastapi.concurrency import run_in_threadpool
from starlette.datastructures import MutableHeaders
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from rksp.service.errors import (
    ApiError,
    BodyLimit,
    error_response,
    install_handlers,
    request_id,
)
from rksp.service.metrics import Metrics
from rksp.service.runner import PlanRunner, open_runner
from rksp.service.settings import Settings
from rksp.service.store import SessionStore, open_store


@dataclass
class ServiceState:
    """What the routers need: the settings, the store, the runner, the workers' warm-up
    times (s), and the metrics."""

    settings: Settings
    store: SessionStore
    runner: PlanRunner
    warm_up_s: list[float]
    metrics: Metrics


def state_of(request: Request) -> ServiceState:
    """Dependency: the running service's state."""
    state: ServiceState = request.app.state.rksp
    return state


def owner_of(request: Request) -> str:
    """Dependency: the caller's id (a digest of its API key; "" when keys are off), or
    401 ``UNAUTHORIZED``.  The key comes as ``Authorization: Bearer KEY`` or
    ``X-API-Key: KEY``."""
    keys = state_of(request).settings.api_keys
    if not keys:
        return ""
    header = request.headers.get("authorization", "")
    key = header[7:].strip() if header.lower().startswith("bearer ") else ""
    key = key or request.headers.get("x-api-key", "").strip()
    if key not in keys:
        raise ApiError(401, "UNAUTHORIZED", "a valid API key is required"
                       " (Authorization: Bearer KEY)")
    return hashlib.sha256(key.encode()).hexdigest()[:16]


#: dependencies of the routers
State = Annotated[ServiceState, Depends(state_of)]
Owner = Annotated[str, Depends(owner_of)]


#: s between the API process's checkpoints of the embedded store (the re-planning
#: processes leave them to others: :mod:`rksp.service.store_sqlite`)
CHECKPOINT_EVERY_S = 1.0


def create_app(settings: Settings) -> FastAPI:
    """The service application for ``settings`` (see :mod:`rksp.service.settings`)."""

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        store = open_store(settings.data_dir, settings.redis_url, settings.session_ttl_s,
                           checkpoint_every_s=CHECKPOINT_EVERY_S)
        runner = open_runner(settings, lambda status: metrics.plans.labels(status).inc())
        warm = await run_in_threadpool(runner.warm)
        app.state.rksp = ServiceState(settings, store, runner, warm, metrics)
        try:
            yield
        finally:
            runner.close()
            store.close()

    app = FastAPI(title="rksp", version="0.1.0", lifespan=lifespan,
                  description="Kinodynamic trajectory planning for AUVs: plan, then re-plan"
                  " around what the sonar sees (RKSP: RKP + NPO + LRK).")
    install_handlers(app)
    metrics = Metrics()
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    app.add_middleware(RequestMetrics, metrics=metrics, max_bytes=settings.max_body_bytes)

    from rksp.service.routes import router

    app.include_router(router)
    return app


class RequestMetrics:
    """ASGI middleware (outermost): every response carries the request's id
    (``X-Request-ID``); a body whose ``Content-Length`` is over ``max_bytes`` is refused
    413 before it is read; each request's latency is observed by route, method and
    status.  A plain ASGI wrapper, not Starlette's ``BaseHTTPMiddleware`` (which runs
    every request's handler in a task of its own and its body through a stream)."""

    def __init__(self, app: ASGIApp, metrics: Metrics, max_bytes: int) -> None:
        self.app, self.metrics, self.max_bytes = app, metrics, max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        request = Request(scope)
        rid = request_id(request)
        started = time.perf_counter()
        status = 500

        async def send_with_id(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = int(message["status"])
                headers = MutableHeaders(scope=message)
                headers["X-Request-ID"] = rid
            await send(message)

        length = request.headers.get("content-length")
        try:
            if length is not None and length.isdigit() and int(length) > self.max_bytes:
                refusal = error_response(request, 413, "PAYLOAD_TOO_LARGE",
                                         f"the body is {int(length)} bytes; at most"
                                         f" {self.max_bytes} are accepted", "body")
                await refusal(scope, receive, send_with_id)
            else:
                await self.app(scope, receive, send_with_id)
        finally:
            route = scope.get("route")
            self.metrics.observe_request(getattr(route, "path", "unmatched"), scope["method"],
                                         status, time.perf_counter() - started)
