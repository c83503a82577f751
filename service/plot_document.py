"""The files ``rksp plot`` reads: a plan or a mission with what its figure needs.

A **plan document** (:func:`plan_document`) is the plan's JSON
(:meth:`~rksp.planner.pipeline.PlanResult.to_json`: ``status``, ``refinement``,
``message``, ``trajectory``, ``waypoints``, ``stats``) plus

- ``scenario``: the scenario as given (the raw JSON object);
- ``plot``: ``{"kind": "plan", "tree": [[[x, y], ...], ...], "rkp_path": [[x, y,
  z], ...] | null}``: the RKP tree's edges (north, east; m), each thinned to a
  few points so that the whole tree holds at most :data:`TREE_POINTS` points,
  and RKP's own path (positions, at most :data:`PATH_POINTS`), which is the
  tree's branch from the root to the vertex nearest the goal (how RKP chooses
  it), recovered exactly from the full tree.  The plan's ``waypoints`` are the
  kept ones: after NPO, the pruned waypoints carried onto the refined path.

A **mission document** (:func:`mission_document`) is the mission's JSON
(:meth:`~rksp.mission.flight.MissionResult.to_json`: ``status``, ``executed``,
``replans``, ``stats``) plus ``scenario`` and ``plot``: ``{"kind": "mission",
"initial": [[x, y, z], ...] | null, "sections": [[[x, y, z], ...], ...],
"first_seen": {id: t}}``: the initial plan's positions, each re-planned
section's, and when the sonar first saw each moving obstacle (s).

Positions are in the scenario's NED frame (m), rounded to 1 cm.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rksp.mission.flight import MissionResult
from rksp.planner.pipeline import PlanResult

#: the most points of the document's tree, and of each path it carries
TREE_POINTS, PATH_POINTS = 40_000, 4_000
#: decimals of the document's positions (m)
DIGITS = 2


def thinned(points: np.ndarray, most: int) -> np.ndarray:
    """Every k-th row of ``points`` (n, d), k the least that leaves at most ``most``
    rows (at least 2), the last row always kept."""
    if len(points) <= most:
        return points
    step = math.ceil((len(points) - 1) / (max(most, 2) - 1))
    rows = list(range(0, len(points), step))
    if rows[-1] != len(points) - 1:
        rows.append(len(points) - 1)
    return points[rows]


def _rounded(points: np.ndarray) -> list[list[float]]:
    return [[round(float(v), DIGITS) + 0.0 for v in row] for row in points]


def rkp_branch(edges: Sequence[np.ndarray], goal: np.ndarray) -> np.ndarray | None:
    """RKP's path (positions, m) as the branch of the tree ``edges`` (each (n, 3), from
    its parent vertex to its child) from the root to the vertex nearest ``goal``; None
    when the edges do not chain up to a root (not one tree)."""
    if not edges:
        return None
    ending = {tuple(e[-1]): i for i, e in enumerate(edges)}
    nearest = int(np.argmin([np.linalg.norm(e[-1] - goal) for e in edges]))
    chain = [nearest]
    while (parent := ending.get(tuple(edges[chain[-1]][0]))) is not None:
        if len(chain) > len(edges):
            return None
        chain.append(parent)
    chain.reverse()
    return np.vstack([edges[chain[0]][:1], *(edges[i][1:] for i in chain)])


def tree_json(edges: Sequence[np.ndarray]) -> list[list[list[float]]]:
    """The tree's edges in the horizontal plane (north, east; m), thinned to at most
    :data:`TREE_POINTS` points in all (at least each edge's two ends)."""
    per_edge = max(2, TREE_POINTS // max(len(edges), 1))
    return [_rounded(thinned(e[:, :2], per_edge)) for e in edges]


def _rkp_path(goal: np.ndarray, result: PlanResult) -> np.ndarray | None:
    """RKP's path recovered from the tree, when RKP found one and the branch has its
    length (to 1 cm: the tree is the plan's); else None."""
    figures = result.stats.rkp.path
    branch = rkp_branch(result.tree_edges, goal)
    if figures is None or branch is None:
        return None
    length = float(np.linalg.norm(np.diff(branch, axis=0), axis=1).sum())
    return branch if abs(length - figures.length_m) < 0.01 else None


def plan_plot_part(goal: np.ndarray, result: PlanResult) -> dict[str, Any]:
    """The ``plot`` object of a plan document (see the module docstring)."""
    branch = _rkp_path(goal, result)
    return {"kind": "plan", "tree": tree_json(result.tree_edges),
            "rkp_path": None if branch is None else _rounded(thinned(branch, PATH_POINTS))}


def mission_plot_part(mission: MissionResult) -> dict[str, Any]:
    """The ``plot`` object of a mission document (see the module docstring)."""
    return {"kind": "mission",
            "initial": (None if mission.initial is None
                        else _rounded(thinned(mission.initial, PATH_POINTS))),
            "sections": [_rounded(thinned(s, PATH_POINTS)) for s in mission.sections],
            "first_seen": {k: round(v, 3) for k, v in mission.first_seen.items()}}


def _goal(scenario_raw: Mapping[str, Any]) -> np.ndarray:
    goal = scenario_raw.get("goal")
    position = goal.get("position") if isinstance(goal, Mapping) else None
    try:
        return np.asarray(position, dtype=float).reshape(3)
    except (TypeError, ValueError, OverflowError):
        raise ValueError("scenario.goal.position: must be 3 numbers (m)") from None


def plan_document(scenario_raw: Mapping[str, Any], result: PlanResult) -> dict[str, Any]:
    """The plan document of ``result`` planned on ``scenario_raw`` (the module docstring).

    Raises
    ------
    ValueError
        ``scenario.goal.position`` is not 3 numbers (the scenario was not the plan's).
    """
    return {**result.to_json(), "scenario": dict(scenario_raw),
            "plot": plan_plot_part(_goal(scenario_raw), result)}


def mission_document(scenario_raw: Mapping[str, Any], mission: MissionResult
                     ) -> dict[str, Any]:
    """The mission document of ``mission`` flown on ``scenario_raw``."""
    return {**mission.to_json(), "scenario": dict(scenario_raw),
            "plot": mission_plot_part(mission)}
