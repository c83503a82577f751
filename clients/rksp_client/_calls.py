"""The calls of the API as data, and their answers as models: everything of the
clients' methods except the sending, shared by the synchronous and the
asynchronous client.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, TypeVar
from urllib.parse import quote

import httpx
from pydantic import BaseModel, ValidationError

from rksp_client._transport import (
    EVENTS_READ_TIMEOUT_S,
    MAX_HOLD_S,
    PLAN_MARGIN_S,
    Call,
)
from rksp_client.errors import APIError, APIResponseValidationError, PlanNotReady, retry_after_s
from rksp_client.types import MAX_BUDGET_S, Plan, PlanAccepted, ReplanResponse, Scenario

Objective = Literal["cruise", "min_time", "min_energy"]
#: a scenario as the clients take it: a model, a JSON object, JSON text or a JSON file
ScenarioLike = Scenario | Mapping[str, Any] | str | Path
#: an obstacle of a re-plan: a model of :mod:`rksp_client.types` or its JSON object
Item = BaseModel | Mapping[str, Any]
ModelT = TypeVar("ModelT", bound=BaseModel)


def scenario_json(scenario: ScenarioLike) -> dict[str, Any]:
    """``scenario`` as a JSON object: a model dumped (None fields left out), a mapping
    copied, a string starting with ``{`` parsed, any other string or path read as a
    JSON file.  The options are the plan call's arguments: a scenario that carries
    ``options`` (a :class:`~rksp_client.types.PlanRequest`) is a ``ValueError``."""
    if isinstance(scenario, BaseModel):
        data: Any = scenario.model_dump(mode="json", exclude_none=True)
    elif isinstance(scenario, Mapping):
        data = dict(scenario)
    elif isinstance(scenario, str) and scenario.lstrip().startswith("{"):
        data = json.loads(scenario)
    elif isinstance(scenario, str | Path):
        data = json.loads(Path(scenario).read_text(encoding="utf-8"))
    else:
        raise TypeError(f"a scenario is a Scenario, a dict, JSON text or a path to a JSON"
                        f" file, not {type(scenario).__name__}")
    if not isinstance(data, dict):
        raise ValueError(f"a scenario is a JSON object, got {type(data).__name__}")
    if "options" in data:
        raise ValueError("pass the plan options as the call's keyword arguments, not as the"
                         " scenario's 'options'")
    return data


def hold_s(time_budget_s: float) -> float:
    """How long (s) a waiting plan call asks the server to hold the request: the
    budget plus :data:`PLAN_MARGIN_S`, at most :data:`MAX_HOLD_S` (then it polls)."""
    if not math.isfinite(time_budget_s):
        return MAX_HOLD_S
    return max(0.0, min(time_budget_s + PLAN_MARGIN_S, MAX_HOLD_S, MAX_BUDGET_S))


def plan_call(scenario: ScenarioLike, *, seed: int, time_budget_s: float, refine: bool,
              wait_s: float, objective: str, speed: float | None,
              arrive_by_s: float | None) -> Call:
    """``POST /plan`` of ``scenario`` with these options; the HTTP timeout is ``wait_s``
    plus :data:`PLAN_MARGIN_S`."""
    options: dict[str, Any] = {"seed": seed, "time_budget_s": time_budget_s, "refine": refine,
                               "wait_s": wait_s, "objective": objective}
    if speed is not None:
        options["speed"] = speed
    if arrive_by_s is not None:
        options["arrive_by_s"] = arrive_by_s
    timeout = (wait_s if math.isfinite(wait_s) else MAX_BUDGET_S) + PLAN_MARGIN_S
    return Call("POST", "/plan", json={**scenario_json(scenario), "options": options},
                timeout=max(timeout, PLAN_MARGIN_S))


def _path(plan_id: str) -> str:
    return f"/plans/{quote(plan_id, safe='')}"


def get_call(plan_id: str, version: int | None, timeout: float) -> Call:
    """``GET /plans/{id}[?version=N]``."""
    params = None if version is None else {"version": version}
    return Call("GET", _path(plan_id), params=params, timeout=timeout, idempotent=True)


def cancel_call(plan_id: str, timeout: float) -> Call:
    """``DELETE /plans/{id}`` (not idempotent: see :mod:`rksp_client._transport`)."""
    return Call("DELETE", _path(plan_id), timeout=timeout)


def events_call(plan_id: str) -> Call:
    """``GET /plans/{id}/events``, read with :data:`EVENTS_READ_TIMEOUT_S`."""
    return Call("GET", f"{_path(plan_id)}/events", timeout=EVENTS_READ_TIMEOUT_S,
                idempotent=True)


def _item(item: Item) -> Any:
    return item.model_dump(mode="json", exclude_none=True) if isinstance(item, BaseModel) \
        else dict(item)


def _items(items: Iterable[Item] | Item) -> list[Any]:
    """The JSON objects of ``items`` (one model or mapping on its own: a list of it)."""
    if isinstance(items, BaseModel | Mapping):
        return [_item(items)]
    return [_item(i) for i in items]


def replan_call(plan_id: str, version: int, t: float, *, state: Item | None,
                add: Iterable[Item], update: Iterable[Item], remove: Iterable[str],
                moving: Iterable[Item], timeout: float) -> Call:
    """``POST /replan`` (not retried once sent: see :mod:`rksp_client._transport`)."""
    body: dict[str, Any] = {"plan_id": plan_id, "version": version, "t": t,
                            "add": _items(add), "update": _items(update),
                            "remove": [remove] if isinstance(remove, str) else list(remove),
                            "moving": _items(moving)}
    if state is not None:
        body["state"] = _item(state)
    return Call("POST", "/replan", json=body, timeout=timeout)


def model_of(cls: type[ModelT], response: httpx.Response) -> ModelT:
    """The body of ``response`` as ``cls``, or :class:`APIResponseValidationError`."""
    try:
        return cls.model_validate_json(response.content)
    except ValidationError as err:
        raise APIResponseValidationError(
            response.status_code, None, f"the body is not a {cls.__name__}: {err}",
            request_id=response.headers.get("x-request-id")) from err


def unexpected(response: httpx.Response) -> APIError:
    """An :class:`APIError` for a success status the call does not document."""
    return APIError(response.status_code, None,
                    f"unexpected status for {response.request.method} {response.request.url}",
                    request_id=response.headers.get("x-request-id"))


def plan_answer(response: httpx.Response) -> Plan | PlanAccepted:
    """The answer of ``POST /plan``: the plan (200) or where to fetch it (202)."""
    if response.status_code == 200:
        return model_of(Plan, response)
    if response.status_code == 202:
        return model_of(PlanAccepted, response)
    raise unexpected(response)


@dataclass(frozen=True)
class Poll:
    """One look at a plan: the ``plan`` when it is final (else None), the latest
    ``version`` seen and how long (s) to wait before the next look (``retry_after_s``)."""

    plan: Plan | None
    version: int | None
    retry_after_s: float | None


def poll_answer(response: httpx.Response) -> Poll:
    """A ``GET /plans/{id}`` answer as a :class:`Poll`: final when 200 with
    ``X-Plan-State: done`` (or without the header)."""
    wait = retry_after_s(response)
    if response.status_code == 202:
        return Poll(None, model_of(PlanAccepted, response).version, wait)
    if response.status_code != 200:
        raise unexpected(response)
    if response.headers.get("x-plan-state", "done") != "running":
        return Poll(model_of(Plan, response), None, wait)
    version = json.loads(response.content).get("version")
    return Poll(None, version if isinstance(version, int) else None, wait)


def get_answer(response: httpx.Response, plan_id: str) -> Plan:
    """A ``GET /plans/{id}`` answer as the :class:`Plan`; :class:`PlanNotReady` on a
    202 (no version stored yet)."""
    if response.status_code == 202:
        raise PlanNotReady(f"plan {plan_id!r} has no version yet", plan_id, None,
                           retry_after_s(response))
    if response.status_code != 200:
        raise unexpected(response)
    return model_of(Plan, response)


def cancel_answer(response: httpx.Response) -> Literal["CANCELLED", "DELETED"]:
    """A ``DELETE /plans/{id}`` answer: 202 ``CANCELLED``, 204 ``DELETED``."""
    if response.status_code == 202:
        return "CANCELLED"
    if response.status_code == 204:
        return "DELETED"
    raise unexpected(response)


def replan_answer(response: httpx.Response) -> ReplanResponse:
    """A ``POST /replan`` answer as the :class:`ReplanResponse`."""
    if response.status_code != 200:
        raise unexpected(response)
    return model_of(ReplanResponse, response)


def not_ready(plan_id: str, version: int | None, timeout: float) -> PlanNotReady:
    """The error of a ``wait`` that gave up after ``timeout`` (s)."""
    return PlanNotReady(f"plan {plan_id!r} is still in work after {timeout:g} s (latest"
                        f" version: {version})", plan_id, version)
