"""Plots of plans: top view (obstacles, tree, path), depth profile, controls."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from rksp.mission.flight import MissionResult
from rksp.planner.core.outcome import ReplanStatus
from rksp.planner.core.scenario import Obstacle, Scenario
from rksp.planner.pipeline import PlanResult


def _footprint(ob: Obstacle) -> np.ndarray:
    """Horizontal outline (N, 2) of an obstacle in (x north, y east)."""
    if ob.type == "box":
        hx, hy = ob.size[0] / 2, ob.size[1] / 2
        corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy], [hx, hy]])
        c, s = np.cos(ob.yaw), np.sin(ob.yaw)
        return corners @ np.array([[c, s], [-s, c]]) + ob.center[:2]
    angle = np.linspace(0, 2 * np.pi, 48)
    return ob.center[:2] + ob.radius * np.column_stack([np.cos(angle), np.sin(angle)])


def _frame(top: Any, scenario: Scenario) -> None:
    """Start, goal ball, bounds and axis labels of a top view (north up, east right)."""
    import matplotlib.pyplot as plt

    top.plot(scenario.start_position[1], scenario.start_position[0], "g^", ms=10, label="start")
    top.add_patch(plt.Circle((scenario.goal_position[1], scenario.goal_position[0]),
                             scenario.goal_radius, color="tab:red", fill=False, lw=2))
    top.set_xlim(scenario.bounds_min[1], scenario.bounds_max[1])
    top.set_ylim(scenario.bounds_min[0], scenario.bounds_max[0])
    top.set_aspect("equal")
    top.set_xlabel("east y (m)")
    top.set_ylabel("north x (m)")


def plot_plan(path: Path, scenario: Scenario, result: PlanResult) -> None:
    """Write a PNG: top view, depth profile and controls of ``result``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(15, 8))
    top = fig.add_subplot(1, 2, 1)
    for ob in scenario.obstacles:
        outline = _footprint(ob)
        top.fill(outline[:, 1], outline[:, 0], color="0.6", alpha=0.7, lw=0)
    for ob in scenario.unknown_obstacles:
        outline = _footprint(ob)
        top.plot(outline[:, 1], outline[:, 0], color="tab:orange", lw=1, ls="--")
    for edge in result.tree_edges:
        top.plot(edge[:, 1], edge[:, 0], color="tab:green", lw=0.4, alpha=0.5)
    if result.trajectory is not None:
        pos = result.trajectory.states[:, :3]
        top.plot(pos[:, 1], pos[:, 0], color="tab:blue", lw=2, label="path")
    if result.waypoints is not None:
        wp = result.waypoints.positions
        top.plot(wp[:, 1], wp[:, 0], "k.", ms=4, label="waypoints")
    _frame(top, scenario)
    top.set_title(f"{scenario.name}: {result.status.value}, "
                  f"{result.stats.rkp.vertices} vertices")
    top.legend(loc="lower right")
    if result.trajectory is not None:
        t, states, controls = (result.trajectory.t, result.trajectory.states,
                               result.trajectory.controls)
        depth = fig.add_subplot(2, 2, 2)
        depth.plot(t, states[:, 2])
        depth.invert_yaxis()
        depth.set_ylabel("depth z (m)")
        depth.set_title("depth profile")
        ctl = fig.add_subplot(2, 2, 4)
        ctl.plot(t, np.degrees(controls[:, 0]), label="rudder (deg)")
        ctl.plot(t, np.degrees(controls[:, 1]), label="elevator (deg)")
        ctl.plot(t, controls[:, 2], label="thrust (N)")
        ctl.set_xlabel("t (s)")
        ctl.legend()
        ctl.set_title("controls")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_mission(path: Path, scenario: Scenario, mission: MissionResult) -> None:
    """Write a PNG: obstacles (moving ones at a few times), the initial plan, the
    re-planned sections, the executed path, and where the re-plans were made."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, top = plt.subplots(figsize=(9, 9))
    for ob in scenario.obstacles:
        outline = _footprint(ob)
        top.fill(outline[:, 1], outline[:, 0], color="0.6", alpha=0.7, lw=0)
    for ob in scenario.unknown_obstacles:
        outline = _footprint(ob)
        top.fill(outline[:, 1], outline[:, 0], color="tab:orange", alpha=0.6, lw=0)
    end = float(mission.t[-1]) if len(mission.t) else 0.0
    for ob in scenario.moving_obstacles:
        for frac in np.linspace(0.0, 1.0, 5):
            outline = _footprint(ob.moved(frac * end))
            top.plot(outline[:, 1], outline[:, 0], color="tab:purple", lw=1, alpha=0.3 + 0.7 * frac)
    if mission.initial is not None:
        top.plot(mission.initial[:, 1], mission.initial[:, 0], color="0.3", lw=1, ls="--",
                 label="initial plan")
    for i, section in enumerate(mission.sections):
        top.plot(section[:, 1], section[:, 0], color="tab:red", lw=1.5,
                 label="re-planned sections" if i == 0 else None)
    if len(mission.t):
        pos = mission.states[:, :3]
        top.plot(pos[:, 1], pos[:, 0], color="tab:blue", lw=2, alpha=0.7, label="executed")
        for r in mission.replans:
            if r.status is not ReplanStatus.STILL_VALID:
                k = int(np.searchsorted(mission.t, r.t))
                top.plot(pos[k, 1], pos[k, 0], "rx", ms=10)
    _frame(top, scenario)
    top.set_title(f"{scenario.name}: {mission.status.value}; x = re-plans; orange = hidden,"
                  " purple = moving")
    top.legend(loc="lower right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
