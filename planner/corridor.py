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
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planner.scenario import Obstacle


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
                slots: int, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """The ``slots`` nearest obstacles (within ``reach`` m) of each node as half-spaces.

    Returns
    -------
    normals : (N, slots, 3); a zero normal marks an unused slot.
    offsets : (N, slots); node k must satisfy ``normals[k, s] . p_k >= offsets[k, s]``
        (an unused slot has offset -1, always satisfied).
    """
    n = len(points)
    normals = np.zeros((n, slots, 3))
    offsets = -np.ones((n, slots))
    if not obstacles:
        return normals, offsets
    candidates = []
    for ob in obstacles:
        surface = closest_points(points, ob)
        gap = points - surface
        distance = np.linalg.norm(gap, axis=1)
        unit = gap / np.maximum(distance, 1e-9)[:, None]
        candidates.append((distance, unit, surface))
    distance = np.stack([d for d, _, _ in candidates], axis=1)      # (N, M)
    order = np.argsort(distance, axis=1)[:, :slots]
    for k in range(n):
        for s, m in enumerate(order[k]):
            if distance[k, m] > reach:
                break
            _, unit, surface = candidates[m]
            normals[k, s] = unit[k]
            offsets[k, s] = float(unit[k] @ surface[k]) + clearance
    return normals, offsets


def interval_half_spaces(nodes: np.ndarray, obstacles: Sequence[Obstacle], clearance: float,
                         slots: int, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """Half-spaces per node (N+1, 2 * slots): those of the interval before the node and
    those of the interval after it, each taken at its warm-start chord midpoint."""
    mid = 0.5 * (nodes[:-1] + nodes[1:])
    normals, offsets = half_spaces(mid, obstacles, clearance, slots, reach)
    n = len(nodes)
    node_normals = np.zeros((n, 2 * slots, 3))
    node_offsets = -np.ones((n, 2 * slots))
    node_normals[1:, :slots], node_offsets[1:, :slots] = normals, offsets
    node_normals[:-1, slots:], node_offsets[:-1, slots:] = normals, offsets
    return node_normals, node_offsets
