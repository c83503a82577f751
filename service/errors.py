"""The one error body of the service, ``{"error": {"code", "message", "field", "request_id"}}``,
and the handlers that give every failure that shape.

- malformed input (pydantic): 422 ``INVALID_REQUEST``, ``field`` the JSON path of
  the first error (``bounds.min.2``);
- a body over ``RKSP_MAX_BODY_BYTES``: 413 ``PAYLOAD_TOO_LARGE`` (:class:`BodyLimit`);
- a body that is no JSON document: 422 ``INVALID_REQUEST`` on ``body``; an unknown
  route 404 ``NOT_FOUND``, a wrong method 405 ``METHOD_NOT_ALLOWED``;
- :class:`ApiError`: its own status and code (404 ``NOT_FOUND``, 401
  ``UNAUTHORIZED``, 409 ``VERSION_CONFLICT``, 503 ``OVERLOADED`` with
  ``Retry-After``);
- anything else: 500 ``INTERNAL`` with the request id, the traceback logged,
  never sent.
"""

from __future__ import annotations

import logging
import uuid
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from rksp_client.types import ErrorBody, ErrorDetail

LOG = logging.getLogger("rksp.service")


class BodyTooLargeError(Exception):
    """A request body (sent without a length, or longer than it said) over the limit."""


class BodyLimit:
    """ASGI middleware: a body over ``max_bytes`` is refused 413 (``PAYLOAD_TOO_LARGE``):
    at once when its ``Content-Length`` says so, else (chunked) when the bytes received
    pass the limit, before the whole body is read."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app, self.max_bytes = app, max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        received = 0

        async def limited() -> Message:
            nonlocal received
            message = await receive()
            received += len(message.get("body", b""))
            if received > self.max_bytes:
                raise BodyTooLargeError(f"the body passed {self.max_bytes} bytes, the limit")
            return message

        await self.app(scope, limited, send)


class ApiError(Exception):
    """A request the service refuses: HTTP ``status``, error ``code``, ``message``, the
    request ``field`` it concerns, and extra response ``headers`` (``Retry-After``)."""

    def __init__(self, status: int, code: str, message: str, field: str | None = None,
                 headers: dict[str, str] | None = None) -> None:
        super().__init__(message)
        self.status, self.code, self.message = status, code, message
        self.field, self.headers = field, headers or {}


def request_id(request: Request) -> str:
    """The request's id (the caller's ``X-Request-ID``, else a new one)."""
    rid = getattr(request.state, "request_id", None)
    if rid is None:
        rid = request.headers.get("x-request-id") or uuid.uuid4().hex[:16]
        request.state.request_id = rid
    return str(rid)


def error_response(request: Request, status: int, code: str, message: str,
                   field: str | None = None, headers: dict[str, str] | None = None
                   ) -> JSONResponse:
    """The error body as a response."""
    rid = request_id(request)
    body = ErrorBody(error=ErrorDetail(code=code, message=message, field=field, request_id=rid))
    return JSONResponse(body.model_dump(), status_code=status,
                        headers={"X-Request-ID": rid, **(headers or {})})


def _location(loc: tuple[int | str, ...], body: Any) -> str:
    """The JSON path of a pydantic error location in ``body``: without the leading
    ``body`` and without the tags pydantic puts in for a discriminated union (an
    obstacle's ``sphere``, a current's ``grid``: not fields of the request)."""
    parts: list[str] = []
    node = body
    for part in loc[1:] if loc and loc[0] in ("body", "query", "path") else loc:
        if isinstance(node, dict) and part not in node and node.get("type") == part:
            continue
        parts.append(str(part))
        if isinstance(node, dict):
            node = node.get(part)
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
        else:
            node = None
    return ".".join(parts) if parts else "body"


def install_handlers(app: FastAPI) -> None:
    """Register the handlers of the module docstring on ``app``."""

    @app.exception_handler(RequestValidationError)
    async def invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = exc.errors()
        first = errors[0] if errors else {"loc": ("body",), "msg": "invalid request"}
        field = ("body" if first.get("type") == "json_invalid"
                 else _location(tuple(first.get("loc", ("body",))), exc.body))
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        return error_response(request, 422, "INVALID_REQUEST",
                              f"{field}: {first.get('msg', 'invalid')}{more}", field)

    @app.exception_handler(StarletteHTTPException)
    async def routing(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        # FastAPI turns an unreadable body into a 400 whose cause says why
        if isinstance(exc.__cause__, BodyTooLargeError):
            return error_response(request, 413, "PAYLOAD_TOO_LARGE", str(exc.__cause__), "body")
        if exc.status_code == 400:
            return error_response(request, 422, "INVALID_REQUEST",
                                  f"body: not a JSON document ({exc.detail})", "body")
        codes = {404: "NOT_FOUND", 405: "METHOD_NOT_ALLOWED", 401: "UNAUTHORIZED"}
        code = codes.get(exc.status_code, "INVALID_REQUEST")
        return error_response(request, exc.status_code, code,
                              f"{request.method} {request.url.path}: {exc.detail}",
                              headers=dict(exc.headers or {}))

    @app.exception_handler(ApiError)
    async def refused(request: Request, exc: ApiError) -> JSONResponse:
        return error_response(request, exc.status, exc.code, exc.message, exc.field,
                              exc.headers)

    @app.exception_handler(Exception)
    async def crashed(request: Request, exc: Exception) -> JSONResponse:
        LOG.exception("request %s failed", request_id(request))
        return error_response(request, 500, "INTERNAL",
                              f"internal error; quote request id {request_id(request)}")
