"""An independent checker of planned trajectories, written for the tests only.

It shares no code with the planner's validity checker: signed distances
are closed-form numpy geometry, the path is resampled at 0.5 m, the
kinematics are recomputed from the Euler angles.  Every function returns a
list of human-readable violations (empty = pass).
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

RESOLUTION = 0.5  # m


def _box_distance(points: np.ndarray, ob: dict[str, Any]) -> np.ndarray:
    c, s = np.cos(ob.get("yaw", 0.0)), np.sin(ob.get("yaw", 0.0))
    rel = points - np.asarray(ob["center"])
    local = np.column_stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1],
                             rel[:, 2]])
    q = np.abs(local) - np.asarray(ob["size"]) / 2.0
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    inside = np.minimum(q.max(axis=1), 0.0)
    return outside + inside


def _cylinder_distance(points: np.ndarray, ob: dict[str, Any]) -> np.ndarray:
    rel = points - np.asarray(ob["center"])
    radial = np.hypot(rel[:, 0], rel[:, 1]) - ob["radius"]
    axial = np.abs(rel[:, 2]) - ob["height"] / 2.0
    q = np.column_stack([radial, axial])
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


def signed_distance(points: np.ndarray, ob: dict[str, Any]) -> np.ndarray:
    """Signed distance (m) from points (N, 3) to an obstacle of the scenario format."""
    if ob["type"] == "sphere":
        return np.linalg.norm(points - np.asarray(ob["center"]), axis=1) - ob["radius"]
    if ob["type"] == "box":
        return _box_distance(points, ob)
    return _cylinder_distance(points, ob)


def resample(positions: np.ndarray, resolution: float = RESOLUTION) -> np.ndarray:
    """Points along the polyline no more than ``resolution`` apart."""
    pieces = [positions[:1]]
    for a, b in itertools.pairwise(positions):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / resolution)))
        pieces.append(a + np.outer(np.arange(1, n + 1) / n, b - a))
    return np.vstack(pieces)


def _j1(phi: float, theta: float, psi: float) -> np.ndarray:
    cf, sf, ct, st, cp, sp = (np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta),
                              np.cos(psi), np.sin(psi))
    return np.array([[cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
                     [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
                     [-st, ct * sf, ct * cf]])


def check_trajectory(samples: list[dict[str, Any]], scenario: dict[str, Any], *,
                     pitch_limit: float = np.radians(12.0) + 1e-3,
                     fin_limit: float = np.radians(15.0) + 1e-9,
                     require_goal: bool = True) -> list[str]:
    """All violations of a trajectory (shared format) against its scenario."""
    problems: list[str] = []
    t = np.array([s["t"] for s in samples])
    pos = np.array([s["position"] for s in samples])
    att = np.array([s["attitude"] for s in samples])
    vel = np.array([s["velocity"] for s in samples])
    fins = np.array([[s["controls"]["rudder"], s["controls"]["elevator"]] for s in samples])
    start, goal = scenario["start"], scenario["goal"]
    if np.linalg.norm(pos[0] - start["position"]) > 1e-6:
        problems.append(f"starts at {pos[0]}, not at {start['position']}")
    if abs(att[0, 2] - start.get("yaw", 0.0)) > 1e-6:
        problems.append("initial yaw differs from start.yaw")
    if require_goal and np.linalg.norm(pos[-1] - goal["position"]) > goal["radius"] + 1e-9:
        problems.append(f"ends {np.linalg.norm(pos[-1] - goal['position']):.2f} m from goal")
    if np.any(np.diff(t) <= 0) or np.diff(t).max() > 1.0:
        problems.append("sample times not increasing with spacing <= 1 s")
    low, high = np.asarray(scenario["bounds"]["min"]), np.asarray(scenario["bounds"]["max"])
    if np.any(pos < low - 1e-9) or np.any(pos > high + 1e-9):
        problems.append("leaves the bounds")
    dense = resample(pos)
    clearance = scenario.get("clearance", 0.0)
    for ob in scenario["obstacles"]:
        d = signed_distance(dense, ob).min()
        if d < clearance - 1e-6:
            problems.append(f"within {d:.3f} m of obstacle {ob['id']} (clearance {clearance})")
    if np.abs(att[:, 1]).max() > pitch_limit:
        problems.append(f"pitch {np.degrees(np.abs(att[:, 1]).max()):.2f} deg beyond limit")
    if np.abs(fins).max() > fin_limit:
        problems.append(f"fin {np.degrees(np.abs(fins).max()):.2f} deg beyond limit")
    problems.extend(_kinematic_violations(t, pos, att, vel))
    return problems


def _kinematic_violations(t: np.ndarray, pos: np.ndarray, att: np.ndarray,
                          vel: np.ndarray) -> list[str]:
    """Finite-difference position rate against J1(attitude) times body velocity."""
    world = np.array([_j1(*a) @ v for a, v in zip(att, vel, strict=True)])
    rate = np.diff(pos, axis=0) / np.diff(t)[:, None]
    mean_world = 0.5 * (world[:-1] + world[1:])
    error = np.linalg.norm(rate - mean_world, axis=1)
    speed = np.linalg.norm(mean_world, axis=1)
    worst = float((error / np.maximum(speed, 0.1)).max())
    return [] if worst < 0.02 else [f"kinematics inconsistent: relative error {worst:.4f}"]
