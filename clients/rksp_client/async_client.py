"""The asynchronous client of the planner service: :class:`AsyncPlannerClient`, the
methods of :class:`~rksp_client.PlannerClient` as coroutines.

::

    async with AsyncPlannerClient() as client:               # RKSP_URL, RKSP_API_KEY
        accepted = await client.plan(scenario, wait=False)
        async for event in client.events(accepted.plan_id):
            print(event["event"])
"""

from __future__ import annotations

import time
from collections.abc import AsyncIterator, Iterable, Mapping
from types import TracebackType
from typing import Any, Literal, overload

import httpx

from rksp_client import _transport
from rksp_client._base import (
    DEFAULT_POLL_INTERVAL_S,
    DEFAULT_TIMEOUT_S,
    DEFAULT_WAIT_TIMEOUT_S,
    ClientBase,
    plan_timeout,
)
from rksp_client._calls import (
    Item,
    Objective,
    ScenarioLike,
    cancel_answer,
    cancel_call,
    events_call,
    get_answer,
    get_call,
    hold_s,
    not_ready,
    plan_answer,
    plan_call,
    poll_answer,
    replan_answer,
    replan_call,
)
from rksp_client._sse import SSEDecoder, is_done
from rksp_client._transport import REPLAN_TIMEOUT_S, RETRY_STATUSES, Call, connection_error
from rksp_client.errors import error_from_response, retry_after_s
from rksp_client.types import Plan, PlanAccepted, ReplanResponse


class AsyncPlannerClient(ClientBase):
    """An asynchronous client of one planner server; the parameters are those of
    :class:`~rksp_client.PlannerClient` (``http_client`` an ``httpx.AsyncClient``)."""

    def __init__(self, base_url: str | None = None, *, api_key: str | None = None,
                 timeout: float = DEFAULT_TIMEOUT_S, max_retries: int = 3,
                 poll_interval_s: float = DEFAULT_POLL_INTERVAL_S,
                 http_client: httpx.AsyncClient | None = None,
                 headers: Mapping[str, str] | None = None) -> None:
        super().__init__(base_url, api_key, timeout, max_retries, poll_interval_s, headers)
        self._owns_http = http_client is None
        self._http = http_client if http_client is not None else httpx.AsyncClient()

    async def aclose(self) -> None:
        """Close the connections (of the httpx client, if this client made it)."""
        if self._owns_http:
            await self._http.aclose()

    async def __aenter__(self) -> AsyncPlannerClient:
        return self

    async def __aexit__(self, exc_type: type[BaseException] | None,
                        exc: BaseException | None, traceback: TracebackType | None) -> None:
        await self.aclose()

    async def _send(self, call: Call, *, stream: bool = False) -> httpx.Response:
        """``call``'s response (status < 400), after the retries it allows."""
        retry = 0
        while True:
            try:
                response = await self._http.send(self._request(self._http, call),
                                                  stream=stream)
            except httpx.TransportError as exc:
                if retry < self._retry.max_retries and self._retry.retries_exception(exc, call):
                    await _transport.async_sleep(self._retry.delay(retry))
                    retry += 1
                    continue
                raise connection_error(exc, call, retry + 1) from exc
            if response.status_code in RETRY_STATUSES and retry < self._retry.max_retries:
                await response.aclose()
                await _transport.async_sleep(self._retry.delay(retry, retry_after_s(response)))
                retry += 1
                continue
            if response.status_code >= 400:
                await response.aread()
                await response.aclose()
                raise error_from_response(response)
            return response

    @overload
    async def plan(self, scenario: ScenarioLike, *, seed: int = ...,
                   time_budget_s: float = ..., refine: bool = ..., wait: Literal[True] = ...,
                   objective: Objective = ..., speed: float | None = ...,
                   arrive_by_s: float | None = ..., wait_s: float | None = ...,
                   timeout: float | None = ...) -> Plan: ...

    @overload
    async def plan(self, scenario: ScenarioLike, *, seed: int = ...,
                   time_budget_s: float = ..., refine: bool = ..., wait: bool,
                   objective: Objective = ..., speed: float | None = ...,
                   arrive_by_s: float | None = ..., wait_s: float | None = ...,
                   timeout: float | None = ...) -> Plan | PlanAccepted: ...

    async def plan(self, scenario: ScenarioLike, *, seed: int = 0,
                   time_budget_s: float = 30.0, refine: bool = True, wait: bool = True,
                   objective: Objective = "cruise", speed: float | None = None,
                   arrive_by_s: float | None = None, wait_s: float | None = None,
                   timeout: float | None = None) -> Plan | PlanAccepted:
        """Plan ``scenario``; see :meth:`rksp_client.PlannerClient.plan`."""
        started = time.monotonic()
        hold = wait_s if wait_s is not None else (hold_s(time_budget_s) if wait else 0.0)
        call = plan_call(scenario, seed=seed, time_budget_s=time_budget_s, refine=refine,
                         wait_s=hold, objective=objective, speed=speed, arrive_by_s=arrive_by_s)
        answer = plan_answer(await self._send(call))
        if not wait or isinstance(answer, Plan):
            return answer
        left = plan_timeout(time_budget_s, timeout) - (time.monotonic() - started)
        return await self.wait(answer.plan_id, max(left, 0.0))

    async def get(self, plan_id: str, version: int | None = None) -> Plan:
        """A version of a plan; see :meth:`rksp_client.PlannerClient.get`."""
        return get_answer(await self._send(get_call(plan_id, version, self._timeout)), plan_id)

    async def wait(self, plan_id: str, timeout: float = DEFAULT_WAIT_TIMEOUT_S) -> Plan:
        """The final plan; see :meth:`rksp_client.PlannerClient.wait`."""
        deadline, version = time.monotonic() + timeout, None
        while True:
            poll = poll_answer(await self._send(get_call(plan_id, None, self._timeout)))
            if poll.plan is not None:
                return poll.plan
            version = poll.version if poll.version is not None else version
            left = deadline - time.monotonic()
            if left <= 0.0:
                raise not_ready(plan_id, version, timeout)
            pause = self._poll_interval_s if poll.retry_after_s is None else poll.retry_after_s
            await _transport.async_sleep(min(pause, left))

    async def events(self, plan_id: str) -> AsyncIterator[dict[str, Any]]:
        """The plan's server-sent events until ``done``, as dicts (``async for``; the
        stream opens at the first step, and closes at the end or with ``aclose()``)."""
        call = events_call(plan_id)
        response = await self._send(call, stream=True)
        decoder = SSEDecoder()
        try:
            async for line in response.aiter_lines():
                event = decoder.feed(line)
                if event is not None:
                    yield event
                    if is_done(event):
                        return
            last = decoder.flush()
            if last is not None:
                yield last
        except httpx.TransportError as exc:
            raise connection_error(exc, call, 1) from exc
        finally:
            await response.aclose()

    async def cancel(self, plan_id: str) -> Literal["CANCELLED", "DELETED"]:
        """Cancel or delete a plan; see :meth:`rksp_client.PlannerClient.cancel`."""
        return cancel_answer(await self._send(cancel_call(plan_id, self._timeout)))

    async def replan(self, plan_id: str, version: int, t: float, state: Item | None = None,
                     add: Iterable[Item] = (), update: Iterable[Item] = (),
                     remove: Iterable[str] = (), moving: Iterable[Item] = (), *,
                     timeout: float = REPLAN_TIMEOUT_S) -> ReplanResponse:
        """Re-plan a version; see :meth:`rksp_client.PlannerClient.replan` (never
        repeated once sent)."""
        call = replan_call(plan_id, version, t, state=state, add=add, update=update,
                           remove=remove, moving=moving, timeout=timeout)
        return replan_answer(await self._send(call))
