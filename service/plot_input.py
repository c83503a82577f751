"""A plan or mission document read into arrays for the figures, checked field by field.

:func:`plot_input` takes a decoded document (:mod:`rksp.service.plot_document`,
or the plain JSON of ``rksp plan -o`` / ``rksp simulate -o`` / the service, with
the scenario given apart) and returns a :class:`PlotInput`; anything it cannot
plot is a :class:`PlotError` naming the field.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rksp.dynamics.parameters import ParameterError, VehicleParameters
from rksp.planner.core.scenario import Scenario, ScenarioError, parse_scenario

CONTROL_NAMES = ("rudder", "elevator", "thrust")


class PlotError(ValueError):
    """A document that cannot be plotted: ``field`` is its JSON path, ``message`` why."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


@dataclass(frozen=True)
class Replan:
    """A re-plan of a mission: when (s), why, and what came back."""

    t: float
    trigger: str
    status: str


@dataclass(frozen=True)
class PlotInput:
    """What a figure draws: the document's ``kind`` (``plan`` or ``mission``), the
    scenario and its vehicle, the outcome's labels, the main path (``t`` (N,) s,
    ``states`` (N, 12), ``controls`` (N, 3) held from each sample) and, where the
    document has them, the plan's waypoints, RKP's tree and path, and a mission's
    initial plan, re-planned sections, re-plans and first sightings."""

    kind: str
    scenario: Scenario
    vehicle: VehicleParameters
    status: str
    refinement: str | None
    message: str
    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    waypoints: np.ndarray | None = None
    tree: tuple[np.ndarray, ...] = ()
    rkp_path: np.ndarray | None = None
    initial: np.ndarray | None = None
    sections: tuple[np.ndarray, ...] = ()
    replans: tuple[Replan, ...] = ()
    first_seen: dict[str, float] | None = None
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def has_path(self) -> bool:
        """Whether there is a main path (a failed plan has none)."""
        return len(self.t) > 1


def points(raw: Any, path: str, width: int = 3) -> np.ndarray:
    """``raw`` (a list of ``width``-number lists) as an (n, width) float array."""
    try:
        array = np.asarray(raw, dtype=float)
    except (TypeError, ValueError, OverflowError):
        array = np.zeros(0)
    if array.ndim != 2 or array.shape[1] != width or not np.isfinite(array).all():
        raise PlotError(path, f"must be a list of [{', '.join('xyz'[:width])}] lists of"
                              " finite numbers (m)")
    return array


def _is_number(value: Any) -> bool:
    """Whether ``value`` is a finite JSON number (not a boolean)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:          # an integer beyond the float range
        return False


def _vector(sample: Any, key: str, path: str) -> list[float]:
    value = sample.get(key) if isinstance(sample, Mapping) else None
    if not isinstance(value, list) or len(value) != 3 or not all(map(_is_number, value)):
        raise PlotError(f"{path}.{key}", "must be 3 numbers")
    return value


def _samples(raw: Any, path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times (N,), states (N, 12) and controls (N, 3) of a list of samples."""
    if not isinstance(raw, list):
        raise PlotError(path, "must be a list of samples")
    t, states, controls = [], [], []
    for k, sample in enumerate(raw):
        where = f"{path}[{k}]"
        if not isinstance(sample, Mapping) or not _is_number(sample.get("t")):
            raise PlotError(f"{where}.t", "must be a number (s)")
        ctl = sample.get("controls")
        if not isinstance(ctl, Mapping) or not all(_is_number(ctl.get(n)) for n in CONTROL_NAMES):
            raise PlotError(f"{where}.controls", "must hold rudder, elevator (rad) and"
                                                 " thrust (N)")
        t.append(float(sample["t"]))
        states.append([v for key in ("position", "attitude", "velocity", "rates")
                       for v in _vector(sample, key, where)])
        controls.append([float(ctl[n]) for n in CONTROL_NAMES])
    times = np.asarray(t, dtype=float).reshape(-1)
    if len(times) > 1 and not (np.diff(times) > 0).all():
        k = int(np.argmin(np.diff(times) > 0)) + 1
        raise PlotError(f"{path}[{k}].t", "must exceed the previous sample's t")
    return (times, np.asarray(states, dtype=float).reshape(-1, 12),
            np.asarray(controls, dtype=float).reshape(-1, 3))


def _scenario(document: Mapping[str, Any], override: Scenario | Mapping[str, Any] | None
              ) -> Scenario:
    raw = override if override is not None else document.get("scenario")
    if raw is None:
        raise PlotError("scenario", "the document carries no scenario: give the scenario"
                                    " it was planned on")
    if isinstance(raw, Scenario):
        return raw
    try:
        return parse_scenario(raw)
    except ScenarioError as err:
        raise PlotError(f"scenario.{err.path}", err.reason) from None


def _vehicle(scenario: Scenario) -> VehicleParameters:
    try:
        return VehicleParameters.default().with_overrides(scenario.vehicle)
    except ParameterError as err:
        raise PlotError(f"scenario.vehicle.{err.field}", err.reason) from None


def _replans(raw: Any) -> tuple[Replan, ...]:
    if not isinstance(raw, list):
        raise PlotError("replans", "must be a list of re-plan records")
    out = []
    for i, r in enumerate(raw):
        if not isinstance(r, Mapping) or not _is_number(r.get("t")):
            raise PlotError(f"replans[{i}].t", "must be a number (s)")
        out.append(Replan(float(r["t"]), str(r.get("trigger", "")), str(r.get("status", ""))))
    return tuple(out)


def _plot_part(document: Mapping[str, Any], kind: str) -> Mapping[str, Any]:
    part = document.get("plot", {})
    if not isinstance(part, Mapping):
        raise PlotError("plot", "must be an object")
    if part.get("kind", kind) != kind:
        raise PlotError("plot.kind", f"must be {kind!r} for a {kind} document, got"
                                     f" {part.get('kind')!r}")
    return part


def _optional_points(part: Mapping[str, Any], key: str) -> np.ndarray | None:
    raw = part.get(key)
    return None if raw is None else points(raw, f"plot.{key}")


def plot_input(document: Any, scenario: Scenario | Mapping[str, Any] | None = None
               ) -> PlotInput:
    """The :class:`PlotInput` of a decoded document; ``scenario`` (parsed or raw)
    overrides or supplies the document's.

    Raises
    ------
    PlotError
        Not a JSON object; neither a plan (``trajectory``) nor a mission (``executed``);
        no scenario; a malformed field (its path named).
    """
    if not isinstance(document, Mapping):
        raise PlotError("document", "must be a JSON object (a plan or mission document)")
    if "executed" in document:
        kind, key = "mission", "executed"
    elif "trajectory" in document:
        kind, key = "plan", "trajectory"
    else:
        raise PlotError("document", "neither a plan (no trajectory) nor a mission (no"
                                    " executed) document")
    sc = _scenario(document, scenario)
    t, states, controls = _samples(document[key], key)
    part = _plot_part(document, kind)
    common: dict[str, Any] = {
        "kind": kind, "scenario": sc, "vehicle": _vehicle(sc),
        "status": str(document.get("status", "")), "message": str(document.get("message", "")),
        "refinement": (document["refinement"] if kind == "plan"
                       and isinstance(document.get("refinement"), str) else None),
        "t": t, "states": states, "controls": controls,
        "stats": document.get("stats") if isinstance(document.get("stats"), Mapping) else {}}
    if kind == "plan":
        waypoints = document.get("waypoints") or []
        if not isinstance(waypoints, list):
            raise PlotError("waypoints", "must be a list of waypoints")
        tree = part.get("tree") or []
        return PlotInput(
            **common, rkp_path=_optional_points(part, "rkp_path"),
            waypoints=points([w.get("position") if isinstance(w, Mapping) else None
                              for w in waypoints], "waypoints") if waypoints else None,
            tree=tuple(points(e, f"plot.tree[{i}]", 2) for i, e in enumerate(tree)))
    first_seen = part.get("first_seen")
    if first_seen is not None and not (isinstance(first_seen, Mapping) and all(
            map(_is_number, first_seen.values()))):
        raise PlotError("plot.first_seen", "must map obstacle ids to times (s)")
    return PlotInput(
        **common, initial=_optional_points(part, "initial"),
        sections=tuple(points(s, f"plot.sections[{i}]")
                       for i, s in enumerate(part.get("sections") or [])),
        replans=_replans(document.get("replans", [])),
        first_seen=None if first_seen is None else {str(k): float(v)
                                                    for k, v in first_seen.items()})
