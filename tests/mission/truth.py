"""Independent checks of executed flights against the true world, for the mission tests.

They share no code with the mission's own truth (:mod:`rksp.mission.world`): a moving
obstacle's centre is recomputed from the scenario's JSON (and, for one that turns, the
turn's time and velocity), and distances are the closed-form ones of
:mod:`tests.trajectory_check`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from tests.trajectory_check import signed_distance

#: a turn of a moving obstacle: (time s, new velocity m/s)
Turn = tuple[float, Sequence[float]]


def true_centres(ob: Mapping[str, Any], t: np.ndarray, turn: Turn | None = None) -> np.ndarray:
    """Centres (N, 3) m of a moving obstacle of the scenario format at times ``t`` (N,) s:
    on its straight track, or from ``turn`` on, at the turn's velocity."""
    start, velocity = np.asarray(ob["center"], float), np.asarray(ob["velocity"], float)
    centres = start + np.outer(t, velocity)
    if turn is not None:
        t_turn, new = turn
        after = t >= t_turn
        centres[after] = start + velocity * t_turn + np.outer(t[after] - t_turn, new)
    return centres


def moving_gaps(ob: Mapping[str, Any], t: np.ndarray, positions: np.ndarray,
                turn: Turn | None = None) -> np.ndarray:
    """Signed distance (m) from each position (N, 3) to the moving obstacle at its time
    (moving obstacles translate only, so the positions are shifted back instead)."""
    shift = true_centres(ob, t, turn) - np.asarray(ob["center"], float)
    return signed_distance(positions - shift, dict(ob))


def assert_clear(raw: Mapping[str, Any], t: np.ndarray, states: np.ndarray,
                 turns: Mapping[str, Turn] | None = None) -> None:
    """Every sample of a flight ``clearance`` away from every static obstacle (known and
    hidden) and from every moving one on its true track (``turns`` by id)."""
    positions, clearance = states[:, :3], raw["clearance"]
    for ob in raw["obstacles"] + raw["unknown_obstacles"]:
        least = signed_distance(positions, ob).min()
        assert least >= clearance - 1e-6, (ob["id"], least)
    for ob in raw["moving_obstacles"]:
        least = moving_gaps(ob, t, positions, (turns or {}).get(ob["id"])).min()
        assert least >= clearance, (ob["id"], least)


def assert_arrived(raw: Mapping[str, Any], states: np.ndarray) -> None:
    """The flight's last position in the goal ball."""
    goal = raw["goal"]
    distance = np.linalg.norm(states[-1, :3] - np.asarray(goal["position"]))
    assert distance <= goal["radius"], distance
