# ruff: noqa: N818  (the classes are named after the error codes, not "...Error")
"""The exceptions of the client, and the one function that builds them from a response.

Every error the client raises is an :class:`RkspError`::

    RkspError
    ├── APIConnectionError            the server was not reached, or the exchange broke
    │   └── APITimeoutError           ... because a connect, read or write timed out
    ├── PlanNotReady                  no (final) version yet: ``get`` on a 202, ``wait`` timed out
    └── APIError                      the server answered with an error status
        ├── InvalidRequest            422 INVALID_REQUEST (``field``: the JSON path)
        ├── PayloadTooLarge           413 PAYLOAD_TOO_LARGE
        ├── NotFound                  404 NOT_FOUND
        ├── Unauthorized              401 UNAUTHORIZED
        ├── VersionConflict           409 VERSION_CONFLICT (``field`` is ``"version"``)
        ├── Overloaded                503 OVERLOADED (``retry_after_s`` from ``Retry-After``)
        ├── MethodNotAllowed          405 METHOD_NOT_ALLOWED
        ├── InternalServerError       500 INTERNAL (quote ``request_id``)
        └── APIResponseValidationError  a 2xx body that is not the documented model

An :class:`APIError` is built from the service's one error body,
``{"error": {"code", "message", "field", "request_id"}}``
(:class:`rksp_client.types.ErrorBody`): the class is chosen by ``code``; a code
this client does not know gives a plain :class:`APIError`.  A body that is no
such document (a proxy's HTML page) gives the class of its HTTP status, with
``code`` None, or a plain :class:`APIError` for a status without one.
"""

from __future__ import annotations

import math

import httpx
from pydantic import ValidationError

from rksp_client.types import ErrorBody


class RkspError(Exception):
    """The base of every exception of :mod:`rksp_client`."""


class APIConnectionError(RkspError):
    """The request did not get an answer: the connection failed or broke
    (after the retries the call allowed); ``__cause__`` is httpx's exception."""


class APITimeoutError(APIConnectionError):
    """A connect, read or write timed out (after the retries the call allowed)."""


class PlanNotReady(RkspError):
    """Plan ``plan_id`` has no version yet (``get``), or is still in work when
    ``wait`` gave up; ``version`` is the latest one seen (None: none yet) and
    ``retry_after_s`` the server's advice (s), if any."""

    def __init__(self, message: str, plan_id: str, version: int | None = None,
                 retry_after_s: float | None = None) -> None:
        super().__init__(message)
        self.plan_id, self.version, self.retry_after_s = plan_id, version, retry_after_s


class APIError(RkspError):
    """The server refused the request: HTTP ``status``, the error ``code`` (None when
    the body was not the service's error body), its ``message``, the request
    ``field`` it concerns (a JSON path such as ``goal.radius``), the ``request_id``
    to quote, and ``retry_after_s`` (s) when the response said ``Retry-After``."""

    def __init__(self, status: int, code: str | None, message: str, field: str | None = None,
                 request_id: str | None = None, retry_after_s: float | None = None) -> None:
        super().__init__(f"{status} {code or 'HTTP error'}: {message}")
        self.status, self.code, self.message = status, code, message
        self.field, self.request_id, self.retry_after_s = field, request_id, retry_after_s


class InvalidRequest(APIError):
    """422 ``INVALID_REQUEST``: malformed input; ``field`` names where."""


class PayloadTooLarge(APIError):
    """413 ``PAYLOAD_TOO_LARGE``: the body is over the server's ``RKSP_MAX_BODY_BYTES``."""


class NotFound(APIError):
    """404 ``NOT_FOUND``: no such plan (or version, or route), or another key's plan."""


class Unauthorized(APIError):
    """401 ``UNAUTHORIZED``: no valid API key (``api_key`` / ``RKSP_API_KEY``)."""


class VersionConflict(APIError):
    """409 ``VERSION_CONFLICT``: the re-planned version is not the plan's latest."""


class Overloaded(APIError):
    """503 ``OVERLOADED``: too many plans in work; retry after ``retry_after_s``."""


class MethodNotAllowed(APIError):
    """405 ``METHOD_NOT_ALLOWED``: the route does not take this method."""


class InternalServerError(APIError):
    """500 ``INTERNAL``: the server failed; quote ``request_id`` to its operator."""


class APIResponseValidationError(APIError):
    """A success response whose body is not the documented model (a client older or
    newer than the server, or no rksp server at all)."""


#: the error class of each code the service sends
ERROR_CLASSES: dict[str, type[APIError]] = {
    "INVALID_REQUEST": InvalidRequest, "PAYLOAD_TOO_LARGE": PayloadTooLarge,
    "NOT_FOUND": NotFound, "UNAUTHORIZED": Unauthorized,
    "VERSION_CONFLICT": VersionConflict, "OVERLOADED": Overloaded,
    "METHOD_NOT_ALLOWED": MethodNotAllowed, "INTERNAL": InternalServerError,
}
#: the error class of each HTTP status, for a body that is not the error body
STATUS_CLASSES: dict[int, type[APIError]] = {
    422: InvalidRequest, 413: PayloadTooLarge, 404: NotFound, 401: Unauthorized,
    409: VersionConflict, 503: Overloaded, 405: MethodNotAllowed, 500: InternalServerError,
}


def retry_after_s(response: httpx.Response) -> float | None:
    """The response's ``Retry-After`` in seconds (None if absent, negative or not a
    number of seconds: the service never sends an HTTP date)."""
    text = response.headers.get("retry-after")
    if text is None:
        return None
    try:
        value = float(text.strip())
    except ValueError:
        return None
    return value if math.isfinite(value) and value >= 0.0 else None


def error_from_response(response: httpx.Response) -> APIError:
    """The :class:`APIError` (subclass) of an error ``response`` (its body read)."""
    status, wait = response.status_code, retry_after_s(response)
    try:
        detail = ErrorBody.model_validate_json(response.content).error
    except ValidationError:
        cls = STATUS_CLASSES.get(status, APIError)
        text = response.text.strip()[:500] or response.reason_phrase or "no body"
        return cls(status, None, text, None, response.headers.get("x-request-id"), wait)
    cls = ERROR_CLASSES.get(detail.code, APIError)
    return cls(status, detail.code, detail.message, detail.field,
               detail.request_id or response.headers.get("x-request-id"), wait)
