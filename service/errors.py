"""The one error body of the service, ``{"error": {"code", "message", "field", "request_id"}}``,
and the handlers that give every failure that shape.

- malformed input (pydantic): 422 ``INVALID_REQUEST``, ``field`` the JSON path of
  the first error (``bounds.min.2``);
- a body over ``RKSP_MAX_BODY_BYTES``: 413 ``PAYLOAD_TOO_LARGE``;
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

from rksp_client.types import ErrorBody, ErrorDetail

LOG = logging.getLogger("rksp.service")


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
    for part in loc[1:] if loc and loc[0] == "body" else loc:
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
        field = _location(tuple(first.get("loc", ("body",))), exc.body)
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        return error_response(request, 422, "INVALID_REQUEST",
                              f"{field}: {first.get('msg', 'invalid')}{more}", field)

    @app.exception_handler(ApiError)
    async def refused(request: Request, exc: ApiError) -> JSONResponse:
        return error_response(request, exc.status, exc.code, exc.message, exc.field,
                              exc.headers)

    @app.exception_handler(Exception)
    async def crashed(request: Request, exc: Exception) -> JSONResponse:
        LOG.exception("request %s failed", request_id(request))
        return error_response(request, 500, "INTERNAL",
                              f"internal error; quote request id {request_id(request)}")
