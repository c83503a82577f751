"""The top view of a plan or a mission: north up, east right, metres.

Known obstacles grey; hidden ones (unknown to the plan, revealed by the sonar)
orange and hatched; moving ones purple, outlined at five times along their
track (darker later) with the track's centre line, and filled where the sonar
first saw them.  A plan adds RKP's tree, RKP's path, the kept waypoints and the
plan; a mission the initial plan, the re-planned sections, the executed path,
where each re-plan was made and the sonar's cone at each first detection.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Rectangle, Wedge

from rksp.planner.core.scenario import Obstacle, Scenario
from rksp.service.plot_input import PlotInput, Replan
from rksp.service.plot_sonar import Detection

KNOWN, HIDDEN, MOVING = "0.55", "#e69f00", "#7b3fa0"
TREE, RKP, PLAN, INITIAL, SECTION = "#2ca02c", "#d62728", "#1f5fbf", "0.2", "#00a087"
SONAR = "#f0c419"
#: m, the least half-width of a close view of a re-planned section
ZOOM_HALF_M = 60.0

Handles = list[tuple[Any, str]]


def footprint(ob: Obstacle) -> np.ndarray:
    """Horizontal outline (n, 2) of an obstacle in (north, east), m."""
    if ob.type == "box":
        hx, hy = ob.size[0] / 2, ob.size[1] / 2
        corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy], [hx, hy]])
        c, s = np.cos(ob.yaw), np.sin(ob.yaw)
        return corners @ np.array([[c, s], [-s, c]]) + ob.center[:2]
    angle = np.linspace(0, 2 * np.pi, 48)
    return ob.center[:2] + ob.radius * np.column_stack([np.cos(angle), np.sin(angle)])


def _fill(ax: Any, ob: Obstacle, **style: Any) -> None:
    outline = footprint(ob)
    ax.fill(outline[:, 1], outline[:, 0], **style)


def draw_obstacles(ax: Any, inp: PlotInput, end_t: float, handles: Handles) -> None:
    """Known, hidden and moving obstacles (moving ones over ``[0, end_t]`` s)."""
    sc = inp.scenario
    for ob in sc.obstacles:
        _fill(ax, ob, color=KNOWN, lw=0.6, ec="0.35", zorder=2)
    if sc.obstacles:
        handles.append((Patch(fc=KNOWN, ec="0.35"), "known obstacle"))
    for ob in sc.unknown_obstacles:
        _fill(ax, ob, fc=HIDDEN, ec="#8a5a00", hatch="///", lw=1.0, alpha=0.85, zorder=2)
    if sc.unknown_obstacles:
        label = ("hidden obstacle (found by the sonar)" if inp.kind == "mission"
                 else "hidden obstacle (unknown to the plan)")
        handles.append((Patch(fc=HIDDEN, ec="#8a5a00", hatch="///"), label))
    seen = inp.first_seen or {}
    for ob in sc.moving_obstacles:
        for frac in np.linspace(0.0, 1.0, 5):
            outline = footprint(ob.moved(frac * end_t))
            ax.plot(outline[:, 1], outline[:, 0], color=MOVING, lw=1.0,
                    alpha=0.25 + 0.75 * frac, zorder=3)
        track = np.array([ob.moved(f * end_t).center for f in (0.0, 0.45, 0.55, 1.0)])
        ax.plot(track[:, 1], track[:, 0], color=MOVING, lw=1.0, ls="--", zorder=3)
        ax.annotate("", xy=(track[2, 1], track[2, 0]), xytext=(track[1, 1], track[1, 0]),
                    arrowprops={"arrowstyle": "-|>", "color": MOVING, "lw": 1.0,
                                "mutation_scale": 16}, zorder=3, in_layout=False)
        ax.text(ob.center[1], ob.center[0], f" {ob.id}", color=MOVING, fontsize=9, zorder=6,
                clip_on=True, in_layout=False)
        if ob.id in seen:
            _fill(ax, ob.moved(seen[ob.id]), color=MOVING, alpha=0.6, zorder=3)
    if sc.moving_obstacles:
        handles.append((Line2D([], [], color=MOVING, lw=1.0, ls="--", marker=">"),
                        f"moving obstacle track, 0-{end_t:.0f} s"))
        if seen:
            handles.append((Patch(fc=MOVING, alpha=0.6), "moving obstacle when first seen"))
        if inp.has_path:
            _closest_approaches(ax, inp, handles)


def _closest_approaches(ax: Any, inp: PlotInput, handles: Handles) -> None:
    """Each moving obstacle where it is when the vehicle passes closest to its centre,
    joined to the vehicle then, with the distance (m) between the centre and the path."""
    for ob in inp.scenario.moving_obstacles:
        centres = ob.center + inp.t[:, None] * ob.velocity
        gaps = np.linalg.norm(inp.states[:, :3] - centres, axis=1)
        k = int(np.argmin(gaps))
        _fill(ax, ob.moved(float(inp.t[k])), fc=MOVING, ec="k", lw=1.0, zorder=8)
        vehicle, centre = inp.states[k, :3], centres[k]
        ax.plot([vehicle[1], centre[1]], [vehicle[0], centre[0]], color="k", lw=0.8, zorder=8)
        ax.annotate(f"{gaps[k]:.0f} m at {inp.t[k]:.0f} s", (centre[1], centre[0]),
                    xytext=(6, 4), textcoords="offset points", fontsize=8.5, zorder=10,
                    clip_on=True, in_layout=False,
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "alpha": 0.75, "lw": 0})
    handles.append((Patch(fc=MOVING, ec="k"), "moving obstacle at closest approach"))


def draw_frame(ax: Any, sc: Scenario, handles: Handles) -> None:
    """Bounds, start (with its heading), goal ball, axis labels and limits."""
    lo, hi = sc.bounds_min, sc.bounds_max
    ax.add_patch(Rectangle((lo[1], lo[0]), hi[1] - lo[1], hi[0] - lo[0], fill=False,
                           ec="0.1", lw=1.2, ls="-", zorder=1))
    start, goal = sc.start_position, sc.goal_position
    span = max(hi[0] - lo[0], hi[1] - lo[1])
    arrow = 0.05 * span
    ax.annotate("", xy=(start[1] + arrow * math.sin(sc.start_yaw),
                        start[0] + arrow * math.cos(sc.start_yaw)),
                xytext=(start[1], start[0]),
                arrowprops={"arrowstyle": "-|>", "color": "#117733", "lw": 2}, zorder=8)
    ax.plot(start[1], start[0], "^", color="#117733", ms=12, mec="k", zorder=9)
    ax.add_patch(Circle((goal[1], goal[0]), sc.goal_radius, fc="#cc3311", ec="k", alpha=0.35,
                        zorder=8))
    ax.plot(goal[1], goal[0], "*", color="#cc3311", ms=16, mec="k", zorder=9)
    middle = (lo + hi) / 2
    for point, text in ((start, f"start ({start[2]:.0f} m deep)"),
                        (goal, f"goal ({goal[2]:.0f} m deep)")):
        east_half = point[1] > middle[1]       # label towards the middle, inside the bounds
        ax.annotate(text, (point[1], point[0]), xytext=(-10 if east_half else 10, -18),
                    textcoords="offset points", ha="right" if east_half else "left",
                    fontsize=10, weight="bold", zorder=10,
                    bbox={"boxstyle": "round,pad=0.2", "fc": "white", "alpha": 0.8, "lw": 0})
    handles += [(Line2D([], [], marker="^", color="#117733", mec="k", ms=10, ls=""),
                 "start (arrow: heading)"),
                (Line2D([], [], marker="*", color="#cc3311", mec="k", ms=13, ls=""),
                 f"goal (ball of {sc.goal_radius:g} m)"),
                (Patch(fill=False, ec="0.1"), "bounds")]
    pad = 0.02 * span
    ax.set_xlim(lo[1] - pad, hi[1] + pad)
    ax.set_ylim(lo[0] - pad, hi[0] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("east y (m)")
    ax.set_ylabel("north x (m)")


def _path(ax: Any, points: np.ndarray, handles: Handles, label: str, **style: Any) -> None:
    (line,) = ax.plot(points[:, 1], points[:, 0], **style)
    handles.append((line, label))


def draw_plan(ax: Any, inp: PlotInput, plan_label: str, handles: Handles) -> None:
    """RKP's tree and path, the waypoints and the plan."""
    if inp.tree:
        segments = [edge[:, ::-1] for edge in inp.tree]
        ax.add_collection(LineCollection(segments, colors=TREE, lw=0.5, alpha=0.45, zorder=4))
        handles.append((Line2D([], [], color=TREE, lw=1), f"RKP tree ({len(inp.tree)} edges)"))
    if inp.rkp_path is not None and inp.refinement != "NOT_REQUESTED":
        _path(ax, inp.rkp_path, handles, "RKP path (initial)", color=RKP, lw=1.6, ls="--",
              zorder=5)
    if inp.has_path:
        _path(ax, inp.states, handles, plan_label, color=PLAN, lw=2.4, zorder=6)
    if inp.waypoints is not None:
        label = ("RKP vertices" if inp.refinement == "NOT_REQUESTED"
                 else "pruned waypoints (on the plan)")
        _path(ax, inp.waypoints, handles, label, color="k", marker="o", ms=6, mfc="white",
              mew=1.5, ls="", zorder=7)


def sections_by_replan(inp: PlotInput) -> list[tuple[Replan | None, np.ndarray]]:
    """Each re-planned section with the re-plan that made it: a mission keeps one section
    per re-plan that changed the plan, in order (None when the records do not match)."""
    changed = [r for r in inp.replans if r.status != "STILL_VALID"]
    if len(changed) != len(inp.sections):
        return [(None, section) for section in inp.sections]
    return list(zip(changed, inp.sections, strict=True))


def draw_zoom(ax: Any, inp: PlotInput, detections: list[Detection], replan: Replan,
              section: np.ndarray) -> None:
    """A close view of one re-planned ``section``: the mission's top view over a square
    around it (at least :data:`ZOOM_HALF_M` m each way)."""
    unused: Handles = []
    draw_obstacles(ax, inp, float(inp.t[-1]), unused)
    draw_mission(ax, inp, detections, unused)
    middle = (section[:, :2].min(axis=0) + section[:, :2].max(axis=0)) / 2
    half = max(ZOOM_HALF_M, 0.6 * float(np.ptp(section[:, :2], axis=0).max()))
    ax.set_xlim(middle[1] - half, middle[1] + half)
    ax.set_ylim(middle[0] - half, middle[0] + half)
    ax.set_aspect("equal")
    ax.set_title(f"re-plan at t = {replan.t:.0f} s\n({replan.trigger})", fontsize=10)
    ax.set_xlabel("east y (m)")
    ax.set_ylabel("north x (m)")


def draw_mission(ax: Any, inp: PlotInput, detections: list[Detection],
                 handles: Handles) -> None:
    """Initial plan, re-planned sections, executed path, re-plans and sonar cones."""
    sc = inp.scenario
    for d in detections:
        heading = math.degrees(math.atan2(math.sin(d.heading), math.cos(d.heading)))
        # matplotlib angles are counter-clockwise from +x (east); a heading is clockwise
        # from north
        middle = 90.0 - heading
        half = math.degrees(sc.sensor_fov) / 2.0
        ax.add_patch(Wedge((d.position[1], d.position[0]), sc.sensor_range, middle - half,
                           middle + half, fc=SONAR, ec="#9a7d0a", alpha=0.3, zorder=3))
    if detections:
        handles.append((Patch(fc=SONAR, ec="#9a7d0a", alpha=0.3),
                        f"sonar cone at first detection ({sc.sensor_range:g} m,"
                        f" {math.degrees(sc.sensor_fov):.0f}°)"))
    if inp.initial is not None:
        _path(ax, inp.initial, handles, "initial plan", color=INITIAL, lw=1.3, ls="--", zorder=5)
    paired = sections_by_replan(inp)
    replanned = [sec for r, sec in paired if r is None or r.status == "REPLANNED"]
    fallbacks = [sec for r, sec in paired if r is not None and r.status != "REPLANNED"]
    for i, section in enumerate(replanned):
        (line,) = ax.plot(section[:, 1], section[:, 0], color=SECTION, lw=5.0, alpha=0.75,
                          solid_capstyle="round", zorder=6)
        if i == 0:
            handles.append((line, f"re-planned sections, LRK ({len(replanned)})"))
    for i, section in enumerate(fallbacks):
        (line,) = ax.plot(section[:, 1], section[:, 0], color="k", lw=1.0, ls=":", zorder=6)
        if i == 0:
            handles.append((line, f"fallback plans, NO_SAFE_REPLAN ({len(fallbacks)})"))
    if inp.has_path:
        _path(ax, inp.states, handles, "executed path", color=PLAN, lw=1.5, zorder=7)
        marks = {"REPLANNED": ("X", "#cc3311"), "NO_SAFE_REPLAN": ("s", "k")}
        for status, (marker, colour) in marks.items():
            at = [int(np.searchsorted(inp.t, r.t)) for r in inp.replans if r.status == status]
            at = [min(k, len(inp.t) - 1) for k in at]
            if at:
                (line,) = ax.plot(inp.states[at, 1], inp.states[at, 0], marker, color=colour,
                                  ms=9, mec="white", ls="", zorder=9)
                handles.append((line, f"re-plan: {status} ({len(at)})"))
