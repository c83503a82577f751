"""The synchronous client of the planner service: :class:`PlannerClient`.

::

    from rksp_client import PlannerClient

    with PlannerClient("http://127.0.0.1:8000") as client:   # or RKSP_URL, RKSP_API_KEY
        plan = client.plan("scenario.json", seed=1)           # waits for the final plan
        answer = client.replan(plan.plan_id, plan.version, t=60.0, add=[sphere])

Retries and timeouts: :mod:`rksp_client._transport`; errors: :mod:`rksp_client.errors`.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping
from types import TracebackType
from typing import Literal, overload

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
from rksp_client._sse import EventStream
from rksp_client._transport import REPLAN_TIMEOUT_S, RETRY_STATUSES, Call, connection_error
from rksp_client.errors import error_from_response, retry_after_s
from rksp_client.types import Plan, PlanAccepted, ReplanResponse


class PlannerClient(ClientBase):
    """A client of one planner server.

    Parameters
    ----------
    base_url
        The server, e.g. ``http://127.0.0.1:8000``; default ``RKSP_URL``, else that one.
    api_key
        Sent as ``Authorization: Bearer KEY``; default ``RKSP_API_KEY``, else none.
    timeout
        HTTP timeout (s) of ``get``, ``wait``'s looks and ``cancel``; a plan call's is
        its hold plus 10 s, a re-plan's 30 s.
    max_retries
        Retries of one call (connection errors, 429, 503; see :mod:`rksp_client._transport`).
    poll_interval_s
        Pause (s) between two looks at a plan in work when the server gives no ``Retry-After``.
    http_client
        An httpx client to send with (not closed by this one); default a new one.
    headers
        Extra headers of every request.
    """

    def __init__(self, base_url: str | None = None, *, api_key: str | None = None,
                 timeout: float = DEFAULT_TIMEOUT_S, max_retries: int = 3,
                 poll_interval_s: float = DEFAULT_POLL_INTERVAL_S,
                 http_client: httpx.Client | None = None,
                 headers: Mapping[str, str] | None = None) -> None:
        super().__init__(base_url, api_key, timeout, max_retries, poll_interval_s, headers)
        self._owns_http = http_client is None
        self._http = http_client if http_client is not None else httpx.Client()

    def close(self) -> None:
        """Close the connections (of the httpx client, if this client made it)."""
        if self._owns_http:
            self._http.close()

    def __enter__(self) -> PlannerClient:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()

    def _send(self, call: Call, *, stream: bool = False) -> httpx.Response:
        """``call``'s response (status < 400), after the retries it allows."""
        retry = 0
        while True:
            try:
                response = self._http.send(self._request(self._http, call), stream=stream)
            except httpx.TransportError as exc:
                if retry < self._retry.max_retries and self._retry.retries_exception(exc, call):
                    _transport.sleep(self._retry.delay(retry))
                    retry += 1
                    continue
                raise connection_error(exc, call, retry + 1) from exc
            if response.status_code in RETRY_STATUSES and retry < self._retry.max_retries:
                response.close()
                _transport.sleep(self._retry.delay(retry, retry_after_s(response)))
                retry += 1
                continue
            if response.status_code >= 400:
                response.read()
                response.close()
                raise error_from_response(response)
            return response

    @overload
    def plan(self, scenario: ScenarioLike, *, seed: int = ..., time_budget_s: float = ...,
             refine: bool = ..., wait: Literal[True] = ..., objective: Objective = ...,
             speed: float | None = ..., arrive_by_s: float | None = ...,
             wait_s: float | None = ..., timeout: float | None = ...) -> Plan: ...

    @overload
    def plan(self, scenario: ScenarioLike, *, seed: int = ..., time_budget_s: float = ...,
             refine: bool = ..., wait: bool, objective: Objective = ...,
             speed: float | None = ..., arrive_by_s: float | None = ...,
             wait_s: float | None = ..., timeout: float | None = ...
             ) -> Plan | PlanAccepted: ...

    def plan(self, scenario: ScenarioLike, *, seed: int = 0, time_budget_s: float = 30.0,
             refine: bool = True, wait: bool = True, objective: Objective = "cruise",
             speed: float | None = None, arrive_by_s: float | None = None,
             wait_s: float | None = None, timeout: float | None = None
             ) -> Plan | PlanAccepted:
        """Plan a scenario (``POST /plan``).

        Parameters
        ----------
        scenario
            A :class:`~rksp_client.types.Scenario`, a dict, JSON text, or a path to a JSON
            file (docs/scenario-format.md), without ``options``: they are the arguments.
        seed, time_budget_s, refine, objective, speed, arrive_by_s
            The plan's options (:class:`~rksp_client.types.PlanOptions`).
        wait
            Wait for the final plan: hold the request ``wait_s``, then poll it until
            ``X-Plan-State: done``.  False: answer at once.
        wait_s
            How long (s) the server holds the request; default the budget plus 10 s (at
            most 60 s) when waiting, else 0.  The HTTP timeout is ``wait_s`` plus 10 s.
        timeout
            How long (s) to wait in all; default the budget plus 120 s.

        Returns
        -------
        Plan or PlanAccepted
            The final plan (always, with ``wait=True``), or where to fetch it.

        Raises
        ------
        InvalidRequest
            A malformed scenario or option (``field`` names it).
        PlanNotReady
            Still in work after ``timeout``.
        """
        started = time.monotonic()
        hold = wait_s if wait_s is not None else (hold_s(time_budget_s) if wait else 0.0)
        call = plan_call(scenario, seed=seed, time_budget_s=time_budget_s, refine=refine,
                         wait_s=hold, objective=objective, speed=speed, arrive_by_s=arrive_by_s)
        answer = plan_answer(self._send(call))
        if not wait or isinstance(answer, Plan):
            return answer
        left = plan_timeout(time_budget_s, timeout) - (time.monotonic() - started)
        return self.wait(answer.plan_id, max(left, 0.0))

    def get(self, plan_id: str, version: int | None = None) -> Plan:
        """A stored version of a plan (``GET /plans/{id}``).

        Parameters
        ----------
        plan_id
            The plan.
        version
            The version; default the latest stored (which may still be refined).

        Raises
        ------
        NotFound
            No such plan or version (or another key's plan).
        PlanNotReady
            No version is stored yet.
        """
        return get_answer(self._send(get_call(plan_id, version, self._timeout)), plan_id)

    def wait(self, plan_id: str, timeout: float = DEFAULT_WAIT_TIMEOUT_S) -> Plan:
        """The final plan (``X-Plan-State: done``), polled until then: after each
        ``Retry-After`` (s) the server gives, else every ``poll_interval_s``.

        Raises
        ------
        PlanNotReady
            Still in work after ``timeout`` (s).
        """
        deadline, version = time.monotonic() + timeout, None
        while True:
            poll = poll_answer(self._send(get_call(plan_id, None, self._timeout)))
            if poll.plan is not None:
                return poll.plan
            version = poll.version if poll.version is not None else version
            left = deadline - time.monotonic()
            if left <= 0.0:
                raise not_ready(plan_id, version, timeout)
            pause = self._poll_interval_s if poll.retry_after_s is None else poll.retry_after_s
            _transport.sleep(min(pause, left))

    def events(self, plan_id: str) -> EventStream:
        """The plan's server-sent events (past ones first) until ``done``, as dicts.

        The stream is opened now (a :class:`~rksp_client.errors.NotFound` is raised
        here); iterate it once, to the end, or close it (``with``).
        """
        call = events_call(plan_id)
        return EventStream(self._send(call, stream=True), call)

    def cancel(self, plan_id: str) -> Literal["CANCELLED", "DELETED"]:
        """Cancel a plan in work, or delete a finished one (``DELETE /plans/{id}``).

        Returns
        -------
        str
            ``CANCELLED`` (the plan reports status ``CANCELLED`` soon) or ``DELETED``.
        """
        return cancel_answer(self._send(cancel_call(plan_id, self._timeout)))

    def replan(self, plan_id: str, version: int, t: float, state: Item | None = None,
               add: Iterable[Item] = (), update: Iterable[Item] = (),
               remove: Iterable[str] = (), moving: Iterable[Item] = (), *,
               timeout: float = REPLAN_TIMEOUT_S) -> ReplanResponse:
        """Re-plan a version of a plan around new obstacles (``POST /replan``).

        Parameters
        ----------
        plan_id, version
            The plan and the version the vehicle flies (the latest).
        t
            Mission time (s) of the re-plan.
        state
            The vehicle's reported state (:class:`~rksp_client.types.VehicleState` or
            dict); default none.
        add, update
            Static obstacles (models of :mod:`rksp_client.types` or dicts, ``id`` set).
        remove
            Ids of obstacles to remove.
        moving
            Sightings of moving obstacles (``SphereReport``, ``BoxReport`` or dicts).
        timeout
            HTTP timeout (s).  The call is never repeated once sent (see
            :mod:`rksp_client._transport`).

        Raises
        ------
        VersionConflict
            ``version`` is not the plan's latest.
        """
        call = replan_call(plan_id, version, t, state=state, add=add, update=update,
                           remove=remove, moving=moving, timeout=timeout)
        return replan_answer(self._send(call))
