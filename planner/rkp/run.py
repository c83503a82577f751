"""A greedy run along the guide, tried before RKP grows its tree.

Where the guide (:mod:`rksp.planner.rkp.guide`) runs through open water, a
random tree spends most of its time on samples it does not need: flying the
guide edge after edge already reaches the goal.  :func:`run_along` does
that from the tree's root: each edge is steered (the same closed-loop
:class:`~rksp.planner.rkp.steer.Steer`, checked the same way) at the guide
point ``RUN_AIM`` points (``RUN_AIM`` x ``SPACING_M`` m) past the one
nearest the edge's start, or at the goal centre once within ``goal_connect``
m of it.  An edge that cannot be grown (or brings the run no further along the
guide nor nearer the goal) is steered again at nearer guide points
(``RUN_RETRY``); when none grows, the run backs up to the vertex before
(depth first), and it ends after ``max_edges`` steers (``RUN_STEERS`` per
``step`` m of guide, and 8), when the deadline passes, or when it can no
longer be kept.  A run into the goal is kept only when its path is at most
``RUN_STRETCH`` times the guide's length: in a maze the run reaches the goal
after many backed-up steers, 7 % longer than its guide, and the tree, then
pruning, finds a shorter way (2,400-2,447 m against the run's 2,515 m
refined).  So a run ends, unreached, as soon as the length it has flown
plus the guide's length still ahead of it passes that bound: the steers
after could not give a path that is kept.

No random number is drawn, so where the run is not kept the planner grows
the same tree as without it (on the harness's maps: maze-like, where it is
too long, and narrow-passage, where it stops partway).

:func:`sparse_waypoints` keeps every ``RUN_WAYPOINT_EVERY``-th vertex of a
run (and its last) as the path's waypoints: NPO's pruning tries a shortcut
between each pair of waypoints, and a run's nearly straight edges give it
many attempts and none shorter (0.5-7 s on the forest and open water).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from rksp.planner.core.deadline import Deadline
from rksp.planner.rkp.guide import Guide
from rksp.planner.rkp.steer import Steer
from rksp.planner.rkp.tree import Tree

#: guide points past the nearest one that a run's edge is steered at
RUN_AIM = 4
#: nearer aims (guide points past the nearest) tried when an edge cannot be grown
RUN_RETRY = (2, 1)
#: guide points after the last nearest one searched for the next nearest
RUN_WINDOW = 16
#: a run's vertices kept as waypoints: every this many, and the last
RUN_WAYPOINT_EVERY = 4
#: most length of a run's path to the goal, per m of the guide, for it to be kept
RUN_STRETCH = 1.03
#: most steers of a run per ``step`` m of its guide (and 8 more)
RUN_STEERS = 2


@dataclass(frozen=True)
class Run:
    """A run's outcome: the vertex in the goal (None when it did not get there), how
    many edges it steered (grown or not) and how far along the guide it came (index)."""

    reached: int | None
    steers: int
    progress: int


@dataclass
class _Link:
    """A vertex of the run's chain: how far along the guide (index) and how near the goal
    (m) it is, the length flown to it (m), and the aims it has not yet been steered at."""

    vertex: int
    progress: int
    gap: float
    flown: float
    aims: Iterator[np.ndarray]


def _nearest_ahead(guide: Guide, point: np.ndarray, since: int) -> int:
    """Index of the guide point nearest ``point`` (m) among ``RUN_WINDOW`` from ``since``."""
    window = guide.points[since:since + RUN_WINDOW]
    return since + int(np.argmin(np.linalg.norm(window - point, axis=1)))


def _aims(guide: Guide, progress: int, goal: np.ndarray | None) -> list[np.ndarray]:
    """What an edge from guide point ``progress`` is steered at, in turn: the goal centre
    (when given), then the guide points ``RUN_AIM`` and ``RUN_RETRY`` past it."""
    last = len(guide.points) - 1
    ahead = [guide.points[min(progress + k, last)] for k in (RUN_AIM, *RUN_RETRY)]
    return ahead if goal is None else [goal, *ahead]


def run_along(steer: Steer, tree: Tree, guide: Guide, goal_connect: float,
              deadline: Deadline, t_start: float = 0.0, max_edges: int | None = None
              ) -> Run:
    """Grow a chain of edges from ``tree``'s root along ``guide`` (module docstring).

    Parameters
    ----------
    steer : the planner's steer function (its goal is the run's goal).
    tree : a tree holding only its root; the run's vertices are added to it.
    guide : the guide from the root to the goal.
    goal_connect : m from the goal centre within which the run steers at it.
    deadline : checked before each steer; once it has passed the run ends, unreached.
    t_start : s, the root's absolute time.
    max_edges : most edges steered (default: ``RUN_STEERS`` per step's length of the
        guide, and 8).
    """
    if max_edges is None:
        max_edges = RUN_STEERS * math.ceil(guide.length / steer.step) + 8
    goal = steer.goal.position
    gap = float(np.linalg.norm(tree.position(0) - goal))
    # guide length (m) from each of its points to its end
    ahead_m = np.concatenate([np.cumsum(np.linalg.norm(np.diff(guide.points, axis=0),
                                                       axis=1)[::-1])[::-1], [0.0]])
    bound = RUN_STRETCH * guide.length
    # depth first: each vertex on the chain with the aims it has left to try
    chain = [_Link(0, 0, gap, 0.0,
                   iter(_aims(guide, 0, goal if gap <= goal_connect else None)))]
    steers, progress = 0, 0
    while chain and steers < max_edges and not deadline.expired():
        link = chain[-1]
        aim = next(link.aims, None)
        if aim is None:                    # every aim failed here: back to the parent
            chain.pop()
            continue
        steers += 1
        grown = steer(tree.closed_loop[link.vertex], aim, t_start + tree.time[link.vertex])
        if grown.edge is None:
            continue
        child = tree.add(link.vertex, grown.edge, steer.sim.dt * len(grown.edge.controls))
        flown = link.flown + _edge_length(grown.edge.states)
        if grown.reached_goal:
            return Run(child if flown <= bound else None, steers, progress)
        ahead = _nearest_ahead(guide, tree.position(child), link.progress)
        nearer = float(np.linalg.norm(tree.position(child) - goal))
        if ahead <= link.progress and nearer >= link.gap:
            continue                       # no further along: try the next aim
        if flown + ahead_m[ahead] > bound:
            break                          # it could no longer be kept
        progress = max(progress, ahead)
        chain.append(_Link(child, ahead, nearer, flown, iter(
            _aims(guide, ahead, goal if nearer <= goal_connect else None))))
    return Run(None, steers, progress)


def _edge_length(states: np.ndarray) -> float:
    """m flown along an edge's ``states`` (n, >= 3)."""
    return float(np.linalg.norm(np.diff(states[:, :3], axis=0), axis=1).sum())


def sparse_waypoints(branch: list[int], every: int = RUN_WAYPOINT_EVERY) -> list[int]:
    """Every ``every``-th vertex of ``branch`` (the root first) and its last."""
    kept = branch[::every]
    return kept if kept[-1] == branch[-1] else [*kept, branch[-1]]
