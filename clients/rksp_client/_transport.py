"""What the synchronous and the asynchronous client share below the API: the
connection settings, the description of one call, and the retry policy.

Retries (at most ``max_retries`` after the first attempt, default 3):

- a 429 or 503 answer, for every call: the server refused the request before
  doing anything (503 ``OVERLOADED``: the plan was not queued).  The pause is
  the answer's ``Retry-After`` (s, at most :data:`MAX_RETRY_AFTER_S`), else the
  backoff below;
- a connection that could not be made (connect error or timeout, no pooled
  connection free), for every call: the request was never sent;
- a connection that broke or timed out once the request was sent (read/write
  error or timeout, the server hung up), for idempotent calls only
  (``GET``).  ``POST /plan`` would queue a second plan; ``DELETE`` of a plan
  in work cancels it, and a repeated one deletes the cancelled plan;
  ``POST /replan`` may have stored the new version already, and its repetition
  would then be refused 409 ``VERSION_CONFLICT``, which would tell the caller
  that someone else re-planned when it was its own call that won.  Those calls
  raise :class:`~rksp_client.errors.APITimeoutError` /
  :class:`~rksp_client.errors.APIConnectionError` instead; after a re-plan's,
  ``get(plan_id)`` tells whether the version moved on.

The backoff is exponential with full jitter: before retry ``n`` (0-based), a
pause drawn uniformly from ``[0, min(backoff_max_s, backoff_base_s * 2**n)]``.
"""

from __future__ import annotations

import asyncio
import os
import random
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import httpx

from rksp_client._version import __version__
from rksp_client.errors import APIConnectionError, APITimeoutError

#: the server's address when neither ``base_url`` nor ``RKSP_URL`` gives one
DEFAULT_BASE_URL = "http://127.0.0.1:8000"
#: s, the HTTP timeout of a call without a budget of its own (``get``, ``cancel``)
DEFAULT_TIMEOUT_S = 30.0
#: s, the HTTP timeout of a re-plan (the server's own budget is a few seconds)
REPLAN_TIMEOUT_S = 30.0
#: s, added to the time ``POST /plan`` holds the request (its ``wait_s``)
PLAN_MARGIN_S = 10.0
#: s, the most a plan call asks the server to hold the request before polling
MAX_HOLD_S = 60.0
#: s, the read timeout of an event stream (the server sends a keep-alive every 15 s)
EVENTS_READ_TIMEOUT_S = 60.0
#: s, the longest ``Retry-After`` honoured
MAX_RETRY_AFTER_S = 60.0
#: s, the connect timeout of every call
CONNECT_TIMEOUT_S = 10.0
#: statuses retried (for every method): the server did nothing
RETRY_STATUSES = frozenset({429, 503})
#: exceptions retried for every call: the request was never sent
_NOT_SENT = (httpx.ConnectError, httpx.ConnectTimeout, httpx.PoolTimeout)
#: exceptions retried for idempotent calls only: the request may have been handled
_MAYBE_SENT = (httpx.ReadError, httpx.ReadTimeout, httpx.WriteError, httpx.WriteTimeout,
               httpx.RemoteProtocolError)


def sleep(seconds: float) -> None:
    """Pause the synchronous client (a seam for tests)."""
    time.sleep(seconds)


async def async_sleep(seconds: float) -> None:
    """Pause the asynchronous client (a seam for tests)."""
    await asyncio.sleep(seconds)


@dataclass(frozen=True)
class Call:
    """One API call: ``method`` and ``path`` (below the base URL), the JSON body and
    query ``params``, the read ``timeout`` (s), and whether a repetition is harmless
    (``idempotent``)."""

    method: str
    path: str
    json: Any = None
    params: Mapping[str, Any] | None = None
    timeout: float = DEFAULT_TIMEOUT_S
    idempotent: bool = False


@dataclass(frozen=True)
class RetryPolicy:
    """At most ``max_retries`` retries, paused by full-jitter exponential backoff
    (``backoff_base_s`` doubling up to ``backoff_max_s``) or by ``Retry-After``."""

    max_retries: int = 3
    backoff_base_s: float = 0.5
    backoff_max_s: float = 8.0
    rng: random.Random = field(default_factory=random.Random, compare=False)

    def __post_init__(self) -> None:
        if self.max_retries < 0:
            raise ValueError(f"max_retries must be >= 0, got {self.max_retries}")

    def delay(self, retry: int, retry_after_s: float | None = None) -> float:
        """The pause (s) before retry number ``retry`` (0-based)."""
        if retry_after_s is not None:
            return min(retry_after_s, MAX_RETRY_AFTER_S)
        ceiling = min(self.backoff_max_s, self.backoff_base_s * 2.0 ** retry)
        return self.rng.uniform(0.0, ceiling)

    def retries_exception(self, exc: httpx.TransportError, call: Call) -> bool:
        """Whether ``exc`` raised by ``call`` may be retried (the module docstring)."""
        return isinstance(exc, _NOT_SENT) or (call.idempotent and isinstance(exc, _MAYBE_SENT))


def connection_error(exc: httpx.TransportError, call: Call, attempts: int) -> APIConnectionError:
    """The client's exception for httpx's ``exc`` after ``attempts`` attempts."""
    cls = APITimeoutError if isinstance(exc, httpx.TimeoutException) else APIConnectionError
    tried = f" after {attempts} attempts" if attempts > 1 else ""
    return cls(f"{call.method} {call.path}: {type(exc).__name__}: {exc or 'no detail'}{tried}")


def timeout_of(call: Call) -> httpx.Timeout:
    """The httpx timeout of ``call``: its own for reading, :data:`CONNECT_TIMEOUT_S`
    to connect."""
    return httpx.Timeout(call.timeout, connect=min(CONNECT_TIMEOUT_S, call.timeout))


@dataclass(frozen=True)
class Settings:
    """Where the server is (``base_url``, no trailing slash) and the ``api_key`` (None:
    none sent)."""

    base_url: str
    api_key: str | None

    @classmethod
    def resolve(cls, base_url: str | None, api_key: str | None,
                env: Mapping[str, str] | None = None) -> Settings:
        """The arguments, else ``RKSP_URL`` / ``RKSP_API_KEY`` of ``env`` (default
        ``os.environ``, read now), else :data:`DEFAULT_BASE_URL` and no key."""
        env = os.environ if env is None else env
        url = base_url or env.get("RKSP_URL", "").strip() or DEFAULT_BASE_URL
        if not url.startswith(("http://", "https://")):
            raise ValueError(f"base_url must be an http:// or https:// URL, got {url!r}")
        key = api_key if api_key is not None else env.get("RKSP_API_KEY", "").strip()
        return cls(url.rstrip("/"), key or None)

    def headers(self, extra: Mapping[str, str] | None = None) -> dict[str, str]:
        """The headers of every request: the key as ``Authorization: Bearer KEY``."""
        headers = {"Accept": "application/json", "User-Agent": f"rksp-client/{__version__}"}
        if self.api_key:
            headers["Authorization"] = f"Bearer {self.api_key}"
        return {**headers, **(extra or {})}
