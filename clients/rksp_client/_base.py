"""The configuration both clients are built with, and the request of a call."""

from __future__ import annotations

import math
from collections.abc import Mapping

import httpx

from rksp_client._transport import (
    DEFAULT_TIMEOUT_S,
    Call,
    RetryPolicy,
    Settings,
    timeout_of,
)

#: s, between two looks at a plan in work that came without ``Retry-After``
DEFAULT_POLL_INTERVAL_S = 1.0
#: s, how long ``wait`` waits for a plan by default
DEFAULT_WAIT_TIMEOUT_S = 300.0
#: s, added to a plan's budget for the time it may queue, when ``plan`` waits
QUEUE_MARGIN_S = 120.0


def plan_timeout(time_budget_s: float, timeout: float | None) -> float:
    """How long (s) ``plan(wait=True)`` waits in all: ``timeout``, else the budget plus
    :data:`QUEUE_MARGIN_S`."""
    if timeout is not None:
        return timeout
    return time_budget_s + QUEUE_MARGIN_S if math.isfinite(time_budget_s) else QUEUE_MARGIN_S


class ClientBase:
    """What :class:`~rksp_client.PlannerClient` and :class:`~rksp_client.AsyncPlannerClient`
    share: the server's address and key (arguments, else ``RKSP_URL`` and
    ``RKSP_API_KEY`` read now), the default HTTP ``timeout`` (s), the retry policy and
    the polling interval."""

    def __init__(self, base_url: str | None, api_key: str | None, timeout: float,
                 max_retries: int, poll_interval_s: float,
                 headers: Mapping[str, str] | None) -> None:
        if not timeout > 0.0:
            raise ValueError(f"timeout must be > 0 s, got {timeout}")
        if not poll_interval_s >= 0.0:
            raise ValueError(f"poll_interval_s must be >= 0 s, got {poll_interval_s}")
        self._settings = Settings.resolve(base_url, api_key)
        self._timeout = timeout
        self._retry = RetryPolicy(max_retries=max_retries)
        self._poll_interval_s = poll_interval_s
        self._headers = self._settings.headers(headers)

    @property
    def base_url(self) -> str:
        """The server's address (no trailing slash)."""
        return self._settings.base_url

    @property
    def max_retries(self) -> int:
        """The most retries of one call."""
        return self._retry.max_retries

    @property
    def timeout(self) -> float:
        """The HTTP timeout (s) of calls without a budget of their own."""
        return self._timeout

    def __repr__(self) -> str:
        key = "set" if self._settings.api_key else "none"
        return f"{type(self).__name__}(base_url={self.base_url!r}, api_key={key})"

    def _request(self, http: httpx.Client | httpx.AsyncClient, call: Call) -> httpx.Request:
        return http.build_request(call.method, self._settings.base_url + call.path,
                                  json=call.json, params=call.params, headers=self._headers,
                                  timeout=timeout_of(call))


__all__ = ["DEFAULT_POLL_INTERVAL_S", "DEFAULT_TIMEOUT_S", "DEFAULT_WAIT_TIMEOUT_S",
           "ClientBase", "plan_timeout"]
