"""What the mission's sonar saw, recovered from the executed flight for the figures.

The mission pings every :data:`~rksp.mission.flight.SENSE_PERIOD` s: at the
first sample at or after each ping time, from the state there, until the goal.
Replaying those pings over the executed states with the mission's own sonar
model (:func:`rksp.mission.sonar.sensed`) gives when each hidden obstacle was
first seen, exactly; a moving obstacle is taken on its scenario track (straight,
as the mission's world moves it unless a disturbance turns it), and the
mission document's ``first_seen`` times, when present, are the ones used.
The ranges are from the vehicle to each obstacle's horizontal extent, as the
sonar measures it (the centre's distance less the radius, or half the box's
diagonal).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rksp.mission.flight import SENSE_PERIOD
from rksp.mission.sonar import sensed
from rksp.planner.core.scenario import Obstacle
from rksp.service.plot_input import PlotInput


@dataclass(frozen=True)
class Detection:
    """A first sighting: obstacle ``ident`` (``kind`` ``hidden`` or ``moving``) at ``t``
    (s), the vehicle's ``position`` (m, NED) and ``heading`` (rad) then."""

    ident: str
    kind: str
    t: float
    position: np.ndarray
    heading: float


def ping_indices(t: np.ndarray, states: np.ndarray, inp: PlotInput) -> list[int]:
    """The samples at which the mission pinged (as its loop does), while outside the goal."""
    goal, radius = inp.scenario.goal_position, inp.scenario.goal_radius
    out, next_ping = [], 0.0
    for k, time in enumerate(t):
        if np.linalg.norm(states[k, :3] - goal) <= radius:
            break
        if time >= next_ping:
            next_ping += SENSE_PERIOD
            out.append(k)
    return out


def _extent(ob: Obstacle) -> float:
    return float(ob.radius if ob.type != "box" else 0.5 * np.linalg.norm(ob.size[:2]))


def _first_sighting(inp: PlotInput, ob: Obstacle, pings: list[int], moving: bool
                    ) -> int | None:
    sc = inp.scenario
    for k in pings:
        here = ob.moved(float(inp.t[k])) if moving else ob
        if sensed(here, inp.states[k, :3], float(inp.states[k, 5]), sc.sensor_range,
                  sc.sensor_fov):
            return k
    return None


def detections(inp: PlotInput) -> list[Detection]:
    """The first sighting of every hidden and moving obstacle the sonar saw, by time."""
    if inp.kind != "mission" or not inp.has_path:
        return []
    pings = ping_indices(inp.t, inp.states, inp)
    found = []
    for kind, obstacles in (("hidden", inp.scenario.unknown_obstacles),
                            ("moving", inp.scenario.moving_obstacles)):
        for ob in obstacles:
            if kind == "moving" and inp.first_seen is not None:
                if ob.id not in inp.first_seen:
                    continue
                k = min(int(np.searchsorted(inp.t, inp.first_seen[ob.id])), len(inp.t) - 1)
            else:
                sighting = _first_sighting(inp, ob, pings, kind == "moving")
                if sighting is None:
                    continue
                k = sighting
            found.append(Detection(ob.id, kind, float(inp.t[k]), inp.states[k, :3].copy(),
                                   float(inp.states[k, 5])))
    return sorted(found, key=lambda d: d.t)


def ranges(inp: PlotInput, every: int = 1) -> dict[str, np.ndarray]:
    """Range (m) from the vehicle to each hidden and moving obstacle's horizontal extent
    at every ``every``-th sample, by obstacle id."""
    positions, times = inp.states[::every, :3], inp.t[::every]
    out = {}
    for ob in inp.scenario.unknown_obstacles:
        out[ob.id] = np.linalg.norm(positions - ob.center, axis=1) - _extent(ob)
    for ob in inp.scenario.moving_obstacles:
        centres = ob.center + times[:, None] * ob.velocity
        out[ob.id] = np.linalg.norm(positions - centres, axis=1) - _extent(ob)
    return out
