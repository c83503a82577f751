"""Separating half-spaces around a warm-start path: the NLP's clearance constraints.

Every obstacle is convex.  For a warm-start node ``p`` and a nearby
obstacle with closest surface point ``c``, the plane through ``c`` with
normal ``n = (p - c) / |p - c|`` separates the obstacle from ``p``, so any
position with ``n . x >= n . c + clearance`` is at least ``clearance`` from
the obstacle.  The constraints are linear (cheap and well conditioned for
IPOPT) and conservative.  The half-spaces of a shooting interval are
taken at the midpoint of its warm-start chord and imposed on both of its
nodes, so the whole chord between the optimised nodes lies in them
(half-spaces are convex); only the curvature between nodes (tens of cm)
needs the extra margin added to the clearance.

Why planes: compared with smooth signed-distance constraints they are
linear (no non-smooth box distances, easy for IPOPT); compared with a convex
decomposition of the free space they need no geometry beyond closest
points.  The price is conservatism: within one solve the path cannot move
round an obstacle's far side.  A trust region (``TRUST`` m per axis around
the warm start, :mod:`rksp.planner.npo.refine`) keeps the solution where the
planes were computed (they come from obstacles within ``REACH`` m, more than
the trust region's reach), and the certificate checks the flown result with
the exact FCL checker regardless.

A moving obstacle (constant velocity ``v``) gives the plane of its predicted
position at the interval's warm-start midpoint time, grown by the
prediction's uncertainty there; the plane then moves with the obstacle, so at
node ``k``, reached at ``t0 + k T / N``, the constraint is
``n . p_k - (n . v) (k / N) T >= b``: still linear, now also in the free final
time ``T``, so a faster solution has to pass where the obstacle will be at
the new times, not where it was in the warm start.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.validity import GROWTH, MovingObstacle


class HalfSpaces(NamedTuple):
    """Half-spaces per node: node ``k`` must satisfy
    ``normals[k, s] . p_k - drifts[k, s] T >= offsets[k, s]`` for every slot ``s``
    (``normals`` (N+1, slots, 3), ``offsets`` and ``drifts`` (N+1, slots); an unused
    slot has a zero normal and offset -1)."""

    normals: np.ndarray
    offsets: np.ndarray
    drifts: np.ndarray

    @classmethod
    def open_water(cls, intervals: int, slots: int) -> HalfSpaces:
        """No obstacle: the ``intervals`` + 1 nodes with ``slots`` unused slots each."""
        return cls(np.zeros((intervals + 1, slots, 3)), -np.ones((intervals + 1, slots)),
                   np.zeros((intervals + 1, slots)))


def closest_points(points: np.ndarray, ob: Obstacle) -> np.ndarray:
    """Closest surface points (N, 3) of ``ob`` to ``points`` (N, 3) outside it."""
    rel = points - ob.center
    if ob.type == "sphere":
        norm = np.maximum(np.linalg.norm(rel, axis=1, keepdims=True), 1e-12)
        return ob.center + ob.radius * rel / norm
    if ob.type == "box":
        c, s = np.cos(ob.yaw), np.sin(ob.yaw)
        local = np.column_stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1],
                                 rel[:, 2]])
        half = ob.size / 2.0
        clamped = np.clip(local, -half, half)
        inside = np.all(np.abs(local) < half, axis=1)
        if np.any(inside):  # project interior points to the nearest face
            depth = half - np.abs(local[inside])
            axis = np.argmin(depth, axis=1)
            rows = np.nonzero(inside)[0]
            clamped[rows, axis] = np.sign(local[rows, axis]) * half[axis]
        world = np.column_stack([c * clamped[:, 0] - s * clamped[:, 1],
                                 s * clamped[:, 0] + c * clamped[:, 1], clamped[:, 2]])
        return ob.center + world
    radial = np.hypot(rel[:, 0], rel[:, 1])
    scale = np.where(radial > ob.radius, ob.radius / np.maximum(radial, 1e-12), 1.0)
    half_height = ob.height / 2.0
    out = np.column_stack([rel[:, 0] * scale, rel[:, 1] * scale,
                           np.clip(rel[:, 2], -half_height, half_height)])
    inside = (radial <= ob.radius) & (np.abs(rel[:, 2]) <= half_height)
    if np.any(inside):  # interior: push to the side wall
        norm = np.maximum(radial[inside], 1e-12)[:, None]
        out[inside, :2] = rel[inside, :2] / norm * ob.radius
    return ob.center + out


def half_spaces(points: np.ndarray, obstacles: Sequence[Obstacle], clearance: float,
                slots: int, reach: float, shifts: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ``slots`` nearest obstacles (within ``reach`` m) of each point as half-spaces.

    ``shifts`` (N, M, 3), optional: obstacle m stands displaced by ``shifts[k, m]`` (m)
    when seen from point k (a moving obstacle at that point's time).

    Returns
    -------
    normals : (N, slots, 3); a zero normal marks an unused slot.
    offsets : (N, slots); point k must satisfy ``normals[k, s] . p_k >= offsets[k, s]``
        (an unused slot has offset -1, always satisfied).
    chosen : (N, slots) index of the obstacle of each slot, -1 when unused.
    """
    n = len(points)
    normals = np.zeros((n, slots, 3))
    offsets = -np.ones((n, slots))
    chosen = -np.ones((n, slots), dtype=int)
    near = within_reach(points, obstacles, reach, shifts)
    if not len(near):
        return normals, offsets, chosen
    candidates = []
    for m in near:
        shift = np.zeros((n, 3)) if shifts is None else shifts[:, m]
        surface = closest_points(points - shift, obstacles[m]) + shift
        gap = points - surface
        distance = np.linalg.norm(gap, axis=1)
        unit = gap / np.maximum(distance, 1e-9)[:, None]
        candidates.append((distance, unit, surface))
    distance = np.stack([d for d, _, _ in candidates], axis=1)      # (N, near)
    order = np.argsort(distance, axis=1)[:, :slots]
    for k in range(n):
        for s, c in enumerate(order[k]):
            if distance[k, c] > reach:
                break
            _, unit, surface = candidates[c]
            normals[k, s] = unit[k]
            offsets[k, s] = float(unit[k] @ surface[k]) + clearance
            chosen[k, s] = near[c]
    return normals, offsets, chosen


#: obstacles whose centre distances to the points are taken at once (bounds the work array)
REACH_BLOCK = 1024


def within_reach(points: np.ndarray, obstacles: Sequence[Obstacle], reach: float,
                 shifts: np.ndarray | None = None) -> np.ndarray:
    """Indices of the obstacles that may come within ``reach`` m of some point (N, 3):
    all but those whose bounding sphere (about the centre) stays farther than that from
    every point, by array operations; a displaced one (a nonzero ``shifts[:, m]``) is
    always kept.  On a map of 10,000 obstacles the closest points of every obstacle took
    0.5 s of a plan's 3.9; the obstacles left out are never a node's half-space."""
    if not obstacles:
        return np.zeros(0, dtype=int)
    centres = np.array([ob.center for ob in obstacles], dtype=float)
    bound = np.array([ob.radius if ob.type == "sphere"
                      else float(np.hypot(ob.radius, 0.5 * ob.height)) if ob.type == "cylinder"
                      else 0.5 * float(np.linalg.norm(ob.size)) for ob in obstacles])
    keep = np.zeros(len(obstacles), dtype=bool)
    for a in range(0, len(obstacles), REACH_BLOCK):
        gap = points[:, None, :] - centres[None, a:a + REACH_BLOCK, :]
        nearest = np.sqrt((gap * gap).sum(axis=2)).min(axis=0)
        keep[a:a + REACH_BLOCK] = nearest - bound[a:a + REACH_BLOCK] <= reach
    if shifts is not None:
        keep |= np.abs(shifts).max(axis=(0, 2)) > 0.0
    return np.nonzero(keep)[0]


def interval_half_spaces(nodes: np.ndarray, obstacles: Sequence[Obstacle], clearance: float,
                         slots: int, reach: float, moving: Sequence[MovingObstacle] = (),
                         t0: float = 0.0, T0: float = 1.0) -> HalfSpaces:
    """Half-spaces per node (N+1, 2 * slots): those of the interval before the node and
    those of the interval after it, each taken at its warm-start chord midpoint.

    Moving obstacles (optional) are taken where they are predicted at the midpoint's
    warm-start time (``t0 + (i + 1/2) T0 / N`` s for interval i), grown by the
    prediction's uncertainty at that time (:data:`rksp.planner.core.validity.GROWTH`);
    their plane then moves
    with them: at node k, reached at ``t0 + k T / N`` for the final time ``T``, it must
    hold ``normal . p_k - drift_k T >= offset_k`` with ``drift_k = (normal . v) k / N``
    (zero for static obstacles), linear in the node and in ``T``.

    Returns the :class:`HalfSpaces` of the N+1 nodes, 2 ``slots`` each.
    """
    mid = 0.5 * (nodes[:-1] + nodes[1:])
    n = len(mid)
    t_mid = t0 + (np.arange(n) + 0.5) * T0 / n
    every = [*obstacles, *(mo.obstacle for mo in moving)]
    if not every:
        return HalfSpaces.open_water(n, 2 * slots)
    velocity = np.zeros((len(every), 3))
    shifts = None
    if moving:
        velocity[len(obstacles):] = [mo.obstacle.velocity for mo in moving]
        stamps = np.zeros(len(every))
        stamps[len(obstacles):] = [mo.stamp for mo in moving]
        shifts = (t_mid[:, None] - stamps[None, :])[:, :, None] * velocity[None, :, :]
        shifts[:, :len(obstacles)] = 0.0
    normals, offsets, chosen = half_spaces(mid, every, clearance, slots, reach, shifts)
    rate = np.einsum("isd,isd->is", normals, velocity[np.maximum(chosen, 0)])
    rate[chosen < 0] = 0.0                      # (normal . v) per interval slot
    if moving:   # the prediction's uncertainty growth at the midpoint's time
        pad = np.zeros((n, len(every)))
        pad[:, len(obstacles):] = GROWTH * np.abs(t_mid[:, None] - stamps[None, len(obstacles):])
        offsets += np.where(chosen >= 0, np.take_along_axis(pad, np.maximum(chosen, 0), 1), 0.0)
    node_normals = np.zeros((n + 1, 2 * slots, 3))
    node_offsets = -np.ones((n + 1, 2 * slots))
    node_drifts = np.zeros((n + 1, 2 * slots))
    k = np.arange(n + 1)[:, None]
    # the plane at node time t_k: offset_mid + rate (t_k - t_mid), t_k = t0 + k T / N
    constant = offsets + rate * (t0 - t_mid)[:, None]
    node_normals[1:, :slots], node_normals[:-1, slots:] = normals, normals
    node_offsets[1:, :slots], node_offsets[:-1, slots:] = constant, constant
    node_drifts[1:, :slots] = rate * k[1:] / n
    node_drifts[:-1, slots:] = rate * k[:-1] / n
    return HalfSpaces(node_normals, node_offsets, node_drifts)
