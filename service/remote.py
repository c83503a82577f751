"""The mission loop's :class:`~rksp.mission.interface.PlannerInterface` over the
planner service: :class:`RemotePlanner`, through the SDK's
:class:`~rksp_client.PlannerClient`.

- ``plan``: ``POST /plan`` with the scenario and the options, waiting for the final
  version (the refined one, version 2, when refining; the first path otherwise), its
  samples made a :class:`~rksp.planner.core.trajectory.Trajectory` again.
- ``replan``: ``POST /replan`` of the version the vehicle flies.  The mission hands
  over its *cumulative* :class:`~rksp.planner.lrk.update.ObstacleUpdate` (every
  obstacle revealed so far, every moving one's latest report); the service keeps a
  session's change sets and replays them, refusing an ``add`` of an id it knows.  So
  the planner sends only what is new to the session: a static obstacle of a new id in
  ``add``, one whose shape changed in ``update``, newly removed ids in ``remove``, and
  every moving report (the latest one is what the re-planner predicts from).
- The answer's ``section`` is the new plan from the last sample at or before the
  re-plan's ``t`` on (:func:`rksp.service.convert.replan_response`).  It is spliced
  onto the plan the vehicle holds: what comes before the section is history that no
  re-plan changes, and sending it back every call would cost the whole plan's
  samples.  The splice is taken only where the section's first sample is a sample of
  the held plan (same time and state); otherwise the whole version is fetched
  (``GET /plans/{id}?version=N``), never guessed.
- A service that answers the repair at once and refines its section after
  (``refinement_follows``: the refined plan is stored as ``version + 1``) is waited
  for: the planner polls for that version (at most ``refinement_wait_s`` s) and
  returns it, as the library's re-planner returns the refined repair in the same
  call; without it in time, the repair stands (:attr:`RemotePlanner.unrefined`).  A
  refined version stored after that makes the vehicle's version stale: a re-plan
  answered ``409 VERSION_CONFLICT`` is sent again once, on the latest version.
- The call's ``stats`` (the library's :class:`~rksp.planner.lrk.update.ReplanStats`
  as JSON, and ``tried``) become those dataclasses again (:func:`figures_of`), so the
  mission logs a remote re-plan as it logs one in process (a followed refinement's
  figures are those its version stored).

Samples carry times rounded to the microsecond (the shared format); states and
controls are exact.  A mission flown through the service gives the outcome of the
same mission in process, same seed (``tests/service/test_simulate_server.py``).
"""

from __future__ import annotations

import dataclasses
import enum
import time
import types
import typing
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rksp.mission.interface import InitialPlan
from rksp.planner.core.outcome import PlanStatus, Rejection, ReplanStatus
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import MovingObstacle
from rksp.planner.lrk.update import (
    MethodAttempt,
    ObstacleUpdate,
    ReplanMethod,
    ReplanResult,
    ReplanStats,
)
from rksp_client import NotFound, PlannerClient, VersionConflict
from rksp_client.arrays import trajectory_arrays
from rksp_client.types import Plan, ReplanResponse, Sample

#: s between two looks for a re-plan's refined version
REFINEMENT_POLL_S = 0.2


def figures_of(kind: Any, value: Any) -> Any:
    """Decoded JSON (as :func:`~rksp.planner.core.trajectory.json_value` writes a
    result's figures) as the type ``kind`` again: a dataclass (from its fields' type
    hints; keys it has not are ignored, absent ones take their defaults), an enum, a
    tuple, an optional; null stays None (JSON's form of a non-finite number too)."""
    if value is None:
        return None
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if origin in (typing.Union, types.UnionType):
        return figures_of(next(a for a in args if a is not type(None)), value)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(figures_of(args[0], item) for item in value)
        return tuple(figures_of(a, item) for a, item in zip(args, value, strict=True))
    if isinstance(kind, type) and dataclasses.is_dataclass(kind):
        hints = typing.get_type_hints(kind)
        return kind(**{f.name: figures_of(hints[f.name], value[f.name])
                       for f in dataclasses.fields(kind) if f.name in value})
    if isinstance(kind, type) and issubclass(kind, enum.Enum):
        return kind(value)
    return float(value) if kind is float else value


def obstacle_json(ob: Obstacle) -> dict[str, Any]:
    """A static obstacle in the scenario format (its shape's fields only)."""
    data: dict[str, Any] = {"id": ob.id, "type": ob.type, "center": ob.center.tolist()}
    if ob.type == "box":
        data.update(size=ob.size.tolist(), yaw=float(ob.yaw))
    else:
        data["radius"] = float(ob.radius)
    if ob.type == "cylinder":
        data["height"] = float(ob.height)
    return data


def report_json(report: MovingObstacle) -> dict[str, Any]:
    """A moving obstacle's sighting: its shape, ``center`` at ``timestamp_s`` and
    ``velocity`` (the wire's ``SphereReport`` / ``BoxReport``)."""
    return {**obstacle_json(report.obstacle), "velocity": report.obstacle.velocity.tolist(),
            "timestamp_s": float(report.stamp)}


def trajectory_of(samples: Sequence[Sample], water: bool) -> Trajectory:
    """A trajectory of wire samples; ``water``: keep the velocity through the water
    (a current flows), else None (still water: the same as over ground)."""
    a = trajectory_arrays(samples)
    states = np.hstack([a["position"], a["attitude"], a["velocity"], a["rates"]])
    return Trajectory(a["t"], states, a["controls"], a["velocity_water"] if water else None)


class RemotePlanner:
    """:class:`~rksp.mission.interface.PlannerInterface` over the service at
    ``client``: plans ``scenario`` (the decoded JSON; ``problem`` is its parsed form,
    for the current) with these options, then re-plans that plan's session.

    Raises the client's errors (:mod:`rksp_client.errors`) as they come: a mission
    cannot go on without its planner.
    """

    def __init__(self, client: PlannerClient, scenario: Mapping[str, Any],
                 problem: PlanningProblem, *, refine: bool = True, time_budget_s: float = 30.0,
                 options: Mapping[str, Any] | None = None,
                 refinement_wait_s: float = 60.0) -> None:
        self.client, self.scenario, self.problem = client, dict(scenario), problem
        self.refine, self.time_budget_s = refine, time_budget_s
        self.refinement_wait_s = refinement_wait_s
        self.unrefined: list[int] = []   # repaired versions whose refinement did not come
        self.options = {k: v for k, v in (options or {}).items() if v is not None}
        self.plan_id: str | None = None
        self.fetched_versions: list[int] = []   # versions fetched whole (no splice)
        self._sent: dict[str, dict[str, Any]] = {}   # static obstacles the session knows
        self._removed: set[str] = set()
        self._moving: set[str] = set()   # ids of the moving obstacles reported
        self._scenario_obstacles = {ob.id: obstacle_json(ob)
                                    for ob in problem.scenario.obstacles}

    @property
    def _water(self) -> bool:
        return not self.problem.current.is_still

    def plan(self, seed: int) -> InitialPlan | Rejection:
        answer = self.client.plan(self.scenario, seed=seed, time_budget_s=self.time_budget_s,
                                  refine=self.refine, **self.options)
        self.plan_id = answer.plan_id
        if answer.status != PlanStatus.EXACT.value or len(answer.trajectory) < 2:
            known = {s.value for s in PlanStatus}
            return Rejection(answer.message,
                             PlanStatus(answer.status) if answer.status in known else None)
        trajectory = trajectory_of(answer.trajectory, self._water)
        vertices = int((answer.stats.get("rkp") or {}).get("vertices", 0))
        return InitialPlan(trajectory, answer.version, vertices,
                           round(trajectory.length, 3))

    def _changes(self, update: ObstacleUpdate) -> dict[str, Any]:
        """What of ``update`` (cumulative) is new to the session: add, update, remove,
        moving."""
        known = {**self._scenario_obstacles, **self._sent}
        add, changed = [], []
        for ob in update.static:
            data = obstacle_json(ob)
            if ob.id not in known or ob.id in self._removed:
                add.append(data)
            elif known[ob.id] != data:
                changed.append(data)
        remove = [i for i in update.removed
                  if i not in self._removed and (i in known or i in self._moving)]
        return {"add": add, "update": changed, "remove": remove,
                "moving": [report_json(m) for m in update.moving]}

    def replan(self, trajectory: Trajectory, version: int, t_now: float,
               update: ObstacleUpdate) -> ReplanResult:
        if self.plan_id is None:
            raise RuntimeError("replan before plan: the session has no plan yet")
        changes = self._changes(update)
        try:
            answer = self._send(version, t_now, changes)
        except VersionConflict:
            # a refinement stored after we gave up on it: re-plan the latest version
            answer = self._send(self.client.get(self.plan_id).version, t_now, changes)
        for data in changes["add"] + changes["update"]:
            self._sent[data["id"]] = data
            self._removed.discard(data["id"])
        self._removed.update(changes["remove"])
        self._moving.update(m["id"] for m in changes["moving"])
        stats: ReplanStats = figures_of(ReplanStats, answer.stats)
        tried: tuple[MethodAttempt, ...] = figures_of(tuple[MethodAttempt, ...],
                                                      answer.stats.get("tried") or [])
        method = None if answer.method is None else ReplanMethod(answer.method)
        status = ReplanStatus(answer.status)
        if status is ReplanStatus.STILL_VALID:
            return ReplanResult(status, trajectory, answer.version, method, tried, stats)
        refined = self._refined(answer) if answer.refinement_follows else None
        if refined is not None:
            figures = refined.stats.get("replan") or answer.stats
            return ReplanResult(status, trajectory_of(refined.trajectory, self._water),
                                refined.version, method,
                                figures_of(tuple[MethodAttempt, ...], figures.get("tried") or []),
                                figures_of(ReplanStats, figures))
        return ReplanResult(status, self._new_plan(trajectory, answer), answer.version,
                            method, tried, stats)

    def _send(self, version: int, t_now: float, changes: dict[str, Any]) -> ReplanResponse:
        assert self.plan_id is not None
        return self.client.replan(self.plan_id, version, t_now, add=changes["add"],
                                  update=changes["update"], remove=changes["remove"],
                                  moving=changes["moving"])

    def _refined(self, answer: ReplanResponse) -> Plan | None:
        """The refined version that follows the repair ``answer``, once stored (None when it
        is not within ``refinement_wait_s`` s)."""
        assert self.plan_id is not None
        deadline = time.monotonic() + self.refinement_wait_s
        while True:
            try:
                return self.client.get(self.plan_id, answer.version + 1)
            except NotFound:
                if time.monotonic() >= deadline:
                    self.unrefined.append(answer.version)
                    return None
                time.sleep(REFINEMENT_POLL_S)

    def _new_plan(self, held: Trajectory, answer: ReplanResponse) -> Trajectory:
        """The new version: ``held`` up to the answer's section, then the section; or, when
        the section does not start on a sample of ``held``, the whole version fetched."""
        section = trajectory_of(answer.section, self._water)
        k = int(np.searchsorted(held.t, section.t[0]))
        if (k < len(held.t) and held.t[k] == section.t[0]
                and np.array_equal(held.states[k], section.states[0])):
            water = (None if section.velocity_water is None or held.velocity_water is None
                     else np.vstack([held.velocity_water[:k], section.velocity_water]))
            return Trajectory(np.concatenate([held.t[:k], section.t]),
                              np.vstack([held.states[:k], section.states]),
                              np.vstack([held.controls[:k], section.controls]), water)
        self.fetched_versions.append(answer.version)
        assert self.plan_id is not None
        whole = self.client.get(self.plan_id, answer.version)
        return trajectory_of(whole.trajectory, self._water)
