"""Wire <-> domain: the one place the service's pydantic types (``rksp_client.types``)
meet the planner's dataclasses.

- Requests in: a :class:`~rksp_client.types.PlanRequest` becomes the decoded
  scenario JSON the library's :func:`~rksp.planner.core.problem.build_problem`
  takes (:func:`scenario_dict`; the field names are the format's own) and the
  :class:`~rksp.planner.core.objective.Objective` of its options
  (:func:`problem_of`); a :class:`~rksp_client.types.ReplanRequest` becomes an
  :class:`~rksp.planner.lrk.update.ObstacleUpdate` (:func:`obstacle_update`).
- Results out: a :class:`~rksp.planner.pipeline.PlanResult` or a
  :class:`~rksp.planner.core.outcome.Rejection` becomes a
  :class:`~rksp_client.types.Plan` (:func:`plan_of`, :func:`rejected_plan`), a
  :class:`~rksp.planner.lrk.update.ReplanResult` a
  :class:`~rksp_client.types.ReplanResponse` (:func:`replan_response`; the
  re-planning process answers its plain JSON data, :func:`replan_answer`, serialised
  once, without validating what it built itself), every non-finite figure null first
  (:func:`finite_json`).

The library's ``ObstacleUpdate`` is cumulative: a re-plan applies its static
obstacles to the scenario's own, not to the previous call's.  A session
therefore keeps the change set of every re-plan (:func:`changes_json`, in
order) and :func:`obstacle_update` replays them before the new request's: an
added or updated obstacle replaces the one of its id, a removed id drops a
static or moving obstacle, and the latest report of a moving obstacle is the
one the re-planner predicts from (its ``center`` at ``timestamp_s``, constant
``velocity`` from there: :class:`~rksp.planner.core.validity.MovingObstacle`).
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping, Sequence
from typing import Any

import numpy as np

from rksp.planner.core.objective import parse_objective
from rksp.planner.core.outcome import PlanStatus, RefineStatus, Rejection, ReplanStatus
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import Obstacle, ScenarioError, parse_obstacle
from rksp.planner.core.trajectory import Trajectory, json_value
from rksp.planner.core.validity import MovingObstacle
from rksp.planner.lrk.update import ObstacleUpdate, ReplanResult
from rksp.planner.pipeline import PlanResult
from rksp.service.wire_json import FiniteSamples, finite_samples
from rksp_client.types import Plan, PlanRequest, ReplanRequest, ReplanResponse, Scenario

#: the fields of a re-plan request that change obstacles (a session's change set)
CHANGE_FIELDS = ("add", "update", "remove", "moving")


def finite_json(value: Any) -> Any:
    """``value`` (decoded JSON: dicts, lists, numbers) with every non-finite float
    (inf, -inf, nan) replaced by None, so that none reaches a JSON body; tuples
    become lists, dicts and lists are copied."""
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {key: finite_json(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [finite_json(item) for item in value]
    return value


def scenario_dict(request: PlanRequest | Scenario) -> dict[str, Any]:
    """The scenario of ``request`` as the decoded JSON of docs/scenario-format.md:
    the fields sent (None ones left out, so the library's defaults apply), without
    the options."""
    return request.model_dump(exclude_none=True, exclude={"options"})


def problem_of(request: PlanRequest) -> PlanningProblem | Rejection:
    """The planning problem of ``request`` (its scenario and objective options), or
    the library's rejection naming the field (``arrive_by_s``, ``goal.position`` ...)."""
    options = request.options
    objective = parse_objective(options.objective, options.speed, options.arrive_by_s)
    if isinstance(objective, Rejection):
        return objective
    return build_problem(scenario_dict(request), objective)


def plan_from_payload(plan_id: str, version: int, payload: Mapping[str, Any]) -> Plan:
    """The :class:`Plan` of a result's shared-format JSON (``{"status", "refinement",
    "message", "trajectory", "waypoints", "stats"}``), its stats made finite.

    Raises
    ------
    pydantic.ValidationError
        A payload off the format (a non-finite sample: a planner bug, never input).
    """
    return Plan.model_validate({"plan_id": plan_id, "version": version, **payload,
                                "stats": finite_json(payload.get("stats", {}))})


def plan_of(plan_id: str, version: int, result: PlanResult) -> Plan:
    """Version ``version`` (>= 1) of plan ``plan_id``: the planning ``result``."""
    return plan_from_payload(plan_id, version, result.to_json())


def rejected_plan(plan_id: str, version: int, rejection: Rejection) -> Plan:
    """The plan of a request the planner rejected before planning: its status
    (``INVALID_PROBLEM`` when the rejection names none), the message naming the field,
    no trajectory, refinement ``NO_PATH`` and ``stats`` ``{"field": ...}``."""
    status = rejection.status or PlanStatus.INVALID_PROBLEM
    return plan_from_payload(plan_id, version, {
        "status": status.value, "refinement": RefineStatus.NO_PATH.value,
        "message": rejection.message, "trajectory": [], "waypoints": [],
        "stats": {"field": rejection.field}})


def changes_json(request: ReplanRequest) -> dict[str, Any]:
    """The obstacle changes of ``request`` (``add``, ``update``, ``remove``, ``moving``,
    and its time ``t``, s) as JSON, the entry a session appends to its change sets."""
    return request.model_dump(mode="json", include={"t", *CHANGE_FIELDS}, exclude_none=True)


class _Changes:
    """The static obstacles (by id), removed ids and moving reports (by id) so far."""

    def __init__(self) -> None:
        self.static: dict[str, Obstacle] = {}
        self.removed: list[str] = []
        self.moving: dict[str, MovingObstacle] = {}

    def known(self, scenario_ids: Collection[str]) -> set[str]:
        """Ids of the static obstacles now known: the scenario's not removed, and the
        added ones."""
        return (set(scenario_ids) - set(self.removed)) | set(self.static)

    def apply(self, change: Mapping[str, Any], prefix: str) -> None:
        """Apply one change set; ``ScenarioError`` (field path under ``prefix``) on a
        malformed obstacle."""
        for key in ("add", "update"):
            for i, raw in enumerate(change.get(key, [])):
                ob = parse_obstacle(raw, f"{prefix}{key}[{i}]")
                self.static[ob.id] = ob
                if ob.id in self.removed:
                    self.removed.remove(ob.id)
        for ident in change.get("remove", []):
            self.static.pop(ident, None)
            self.moving.pop(ident, None)
            if ident not in self.removed:
                self.removed.append(ident)
        for i, raw in enumerate(change.get("moving", [])):
            shape = {k: v for k, v in raw.items() if k != "timestamp_s"}
            ob = parse_obstacle(shape, f"{prefix}moving[{i}]", moving=True)
            self.moving[ob.id] = MovingObstacle(ob, float(raw["timestamp_s"]))

    def update(self) -> ObstacleUpdate:
        """The cumulative update, as the re-planner takes it."""
        return ObstacleUpdate(tuple(self.static.values()), tuple(self.removed),
                              tuple(self.moving.values()))


def _request_problem(request: ReplanRequest, known: set[str] | None,
                     moving: Collection[str]) -> Rejection | None:
    """An id ``request`` names twice among its static changes, or, with the ``known``
    static ids, an ``add`` of a known id or an ``update``/``remove`` of an unknown one."""
    seen: set[str] = set()
    named = ([("add", i, ob.id) for i, ob in enumerate(request.add)]
             + [("update", i, ob.id) for i, ob in enumerate(request.update)]
             + [("remove", i, ident) for i, ident in enumerate(request.remove)])
    for key, i, ident in named:
        field = f"{key}[{i}]" if key == "remove" else f"{key}[{i}].id"
        if ident in seen:
            return Rejection(f"id {ident!r} is named twice in this request", None, field)
        seen.add(ident)
        if known is None:
            continue
        if key == "add" and ident in known:
            return Rejection(f"obstacle {ident!r} is already known: send it in update",
                             None, field)
        if key == "update" and ident not in known:
            return Rejection(f"no known obstacle {ident!r}: send it in add", None, field)
        if key == "remove" and ident not in known and ident not in moving:
            return Rejection(f"no known obstacle {ident!r}", None, field)
    return None


def obstacle_update(request: ReplanRequest, previous: Sequence[Mapping[str, Any]] = (),
                    known_ids: Collection[str] | None = None) -> ObstacleUpdate | Rejection:
    """The cumulative :class:`ObstacleUpdate` of a session after ``request``.

    Parameters
    ----------
    request : the re-plan request.
    previous : the session's earlier change sets (:func:`changes_json`), in order.
    known_ids : the scenario's static obstacle ids; when given, ``add`` must name a new
        id and ``update`` and ``remove`` a known one (a moving one too, for ``remove``).

    Returns
    -------
    ObstacleUpdate or Rejection
        The update, or why the request cannot apply (``field``: its JSON path, e.g.
        ``update[0].id``; no status: a request error, not a plan's).
    """
    changes = _Changes()
    try:
        for i, change in enumerate(previous):
            changes.apply(change, f"updates[{i}].")
        known = None if known_ids is None else changes.known(known_ids)
        rejection = _request_problem(request, known, changes.moving)
        if rejection is not None:
            return rejection
        changes.apply(request.model_dump(include=set(CHANGE_FIELDS), exclude_none=True), "")
    except ScenarioError as err:
        return Rejection(err.reason, None, err.path)
    return changes.update()


def measured_state(request: ReplanRequest) -> np.ndarray | None:
    """The vehicle's measured 12-state of a re-plan request, or None without one."""
    state = request.state
    if state is None:
        return None
    return np.array([*state.position, *state.attitude, *state.velocity, *state.rates],
                    dtype=float)


def replan_answer(plan_id: str, result: ReplanResult, start_t: float) -> dict[str, Any]:
    """The answer to a re-plan requested at mission time ``start_t`` (s), as the wire's
    JSON data (a :class:`~rksp_client.types.ReplanResponse` without
    ``refinement_follows``): for ``STILL_VALID`` no section; otherwise the new plan's
    samples from the last one at or before ``start_t`` on (``section_from_t`` is that
    sample's time; the re-planned sections and the re-timed rest of the plan all come
    later), as a :class:`~rksp.service.wire_json.FiniteSamples` block, which
    :func:`~rksp.service.wire_json.encode` writes from its arrays.  ``stats`` are the
    call's figures with the methods ``tried``.

    Raises
    ------
    ValueError
        When the new plan holds a non-finite number (JSON has none; never expected of a
        simulated plan, so never answered as if it were one).
    """
    stats = finite_json({**json_value(result.stats), "tried": json_value(result.tried)})
    section: FiniteSamples | list[dict[str, Any]] = []
    section_from_t = None
    tr = result.trajectory
    if result.status is not ReplanStatus.STILL_VALID and len(tr.t):
        first = max(int(np.searchsorted(tr.t, start_t, side="right")) - 1, 0)
        water = None if tr.velocity_water is None else tr.velocity_water[first:]
        ahead = Trajectory(tr.t[first:], tr.states[first:], tr.controls[first:], water)
        section = finite_samples(ahead, f"the re-planned plan of {plan_id!r}")
        section_from_t = float(np.round(ahead.t[:1], 6)[0])   # as its first sample's t
    return {"plan_id": plan_id, "version": result.version, "status": result.status.value,
            "method": None if result.method is None else result.method.value,
            "section_from_t": section_from_t, "section": section, "stats": stats}


def replan_response(plan_id: str, result: ReplanResult, start_t: float) -> ReplanResponse:
    """:func:`replan_answer` as the validated wire type."""
    answer = replan_answer(plan_id, result, start_t)
    section = answer["section"]
    samples = section.as_list() if isinstance(section, FiniteSamples) else section
    return ReplanResponse.model_validate({**answer, "section": samples})
