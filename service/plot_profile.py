"""The depth profile: depth along the path, over the vertical section of the world
under and over its ground track.

The scenarios have no seabed of their own: the depth bounds are the water's
surface and floor (``bounds.min`` and ``bounds.max`` z), and obstacles rising from
the floor are its relief.  So the section is drawn from the obstacles: at each
point of the path's ground track, every obstacle whose footprint holds the
point fills its vertical extent there (a box or cylinder its full height, a
sphere its chord), known ones grey, hidden orange, moving purple (where they
are when the vehicle passes); lighter, those within ``BESIDE_M`` (20 m) of the
track, at their extent nearest to it; below the floor is brown.  The x axis is the
distance along the path's ground track (m).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.colors import to_rgb
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from rksp.planner.core.scenario import Obstacle
from rksp.service.plot_input import PlotInput
from rksp.service.plot_top import HIDDEN, INITIAL, KNOWN, MOVING, PLAN, RKP

FLOOR = "#8c6d46"
#: m, the spacing of the section's columns along the path
SECTION_STEP_M = 1.0
#: m, how far beside the ground track an obstacle is drawn (lighter) in the section
BESIDE_M = 20.0
#: m, the height of the section's rows
SECTION_ROW_M = 0.25
#: the most columns, and the most rows, of the section's image (coarser cells beyond)
SECTION_CELLS = 2000
#: the band drawn below the floor, as a share of the depth range (the legend sits on it)
FLOOR_BAND = 0.3


def along(points: np.ndarray) -> np.ndarray:
    """Horizontal distance (m) along the ground track of ``points`` (n, 3) at each point."""
    steps = np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def vertical_extent(ob: Obstacle, north: np.ndarray, east: np.ndarray, grow: float = 0.0
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Top and bottom depth (m) of ``ob`` at each ground point, or at its footprint's
    nearest point within ``grow`` m of it; NaN where there is none."""
    d = np.column_stack([north - ob.center[0], east - ob.center[1]])
    if ob.type == "box":
        c, s = np.cos(ob.yaw), np.sin(ob.yaw)
        local = d @ np.array([[c, -s], [s, c]])
        inside = ((np.abs(local[:, 0]) <= ob.size[0] / 2 + grow)
                  & (np.abs(local[:, 1]) <= ob.size[1] / 2 + grow))
        half = np.full(len(d), ob.size[2] / 2)
    elif ob.type == "cylinder":
        inside = np.hypot(d[:, 0], d[:, 1]) <= ob.radius + grow
        half = np.full(len(d), ob.height / 2)
    else:
        off = np.maximum(np.hypot(d[:, 0], d[:, 1]) - grow, 0.0)
        inside = off <= ob.radius
        half = np.sqrt(np.clip(ob.radius ** 2 - off ** 2, 0.0, None))
    top = np.where(inside, ob.center[2] - half, np.nan)
    return top, np.where(inside, ob.center[2] + half, np.nan)


def _resampled(s: np.ndarray, t: np.ndarray, states: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance, time and position every :data:`SECTION_STEP_M` m along the path (or
    farther apart on a path so long that the section would have more than
    :data:`SECTION_CELLS` columns)."""
    step = max(SECTION_STEP_M, float(s[-1]) / SECTION_CELLS)
    grid = np.arange(0.0, s[-1] + step, step)
    return grid, np.interp(grid, s, t), np.column_stack(
        [np.interp(grid, s, states[:, i]) for i in range(3)])


def _extent_columns(inp: PlotInput, ob: Obstacle, moving: bool, times: np.ndarray,
                    where: np.ndarray, grow: float) -> tuple[np.ndarray, np.ndarray]:
    """Top and bottom (m) of ``ob`` over each column of the section (NaN: none there);
    a moving obstacle where it is when the vehicle is at the column."""
    north, east, sink = where[:, 0], where[:, 1], np.zeros(len(where))
    if moving:      # in the obstacle's own frame: where the vehicle is relative to it
        north, east = north - ob.velocity[0] * times, east - ob.velocity[1] * times
        sink = ob.velocity[2] * times
    top, bottom = vertical_extent(ob, north, east, grow)
    return top + sink, bottom + sink


def _section(ax: Any, inp: PlotInput, s: np.ndarray, depth_span: tuple[float, float],
             handles: list[tuple[Any, str]]) -> None:
    """The section as an image: obstacles on the ground track (dark) and within
    :data:`BESIDE_M` of it (light), columns every :data:`SECTION_STEP_M` m and rows
    every :data:`SECTION_ROW_M` m (at most :data:`SECTION_CELLS` of each)."""
    grid, times, where = _resampled(s, inp.t, inp.states)
    height = max(SECTION_ROW_M, (depth_span[1] - depth_span[0]) / SECTION_CELLS)
    rows = np.arange(depth_span[0], depth_span[1], height) + height / 2
    image = np.zeros((len(rows), len(grid), 4))
    sc = inp.scenario
    groups = (("known obstacle", KNOWN, sc.obstacles, False),
              ("hidden obstacle", HIDDEN, sc.unknown_obstacles, False),
              ("moving obstacle as passed", MOVING, sc.moving_obstacles, True))
    for label, colour, obstacles, moving in groups:
        rgb, drawn = to_rgb(colour), False
        for grow, alpha in ((BESIDE_M, 0.35), (0.0, 0.95)):
            for ob in obstacles:
                top, bottom = _extent_columns(inp, ob, moving, times, where, grow)
                if not np.isfinite(top).any():
                    continue
                with np.errstate(invalid="ignore"):
                    cells = (rows[:, None] >= top[None, :]) & (rows[:, None] <= bottom[None, :])
                image[cells] = (*rgb, alpha)
                drawn = True
        if drawn:
            handles.append((Patch(fc=colour), f"{label} (light: within {BESIDE_M:g} m)"))
    ax.imshow(image, extent=(grid[0], grid[-1], depth_span[1], depth_span[0]),
              aspect="auto", interpolation="nearest", zorder=2)


def draw_profile(ax: Any, inp: PlotInput, plan_label: str) -> None:
    """The depth profile of ``inp``'s main path (and of RKP's path or the initial plan)."""
    sc = inp.scenario
    handles: list[tuple[Any, str]] = []
    s = along(inp.states[:, :3])
    top, floor = float(sc.bounds_min[2]), float(sc.bounds_max[2])
    low = floor + FLOOR_BAND * (floor - top)
    _section(ax, inp, s, (top, floor), handles)
    ax.axhspan(floor, low, color=FLOOR, alpha=0.7, lw=0, zorder=1)
    ax.axhline(floor, color="k", lw=1.2, zorder=3)
    ax.axhline(top, color="k", lw=1.2, ls=":", zorder=3)
    handles += [(Patch(fc=FLOOR, alpha=0.7), f"floor (depth bound {floor:g} m)"),
                (Line2D([], [], color="k", ls=":"), f"surface bound ({top:g} m)")]
    other = inp.rkp_path if inp.kind == "plan" else inp.initial
    if other is not None and inp.refinement != "NOT_REQUESTED":
        label = "RKP path (initial)" if inp.kind == "plan" else "initial plan"
        (line,) = ax.plot(along(other), other[:, 2], color=RKP if inp.kind == "plan" else INITIAL,
                          lw=1.3, ls="--", zorder=4)
        handles.append((line, label))
    (line,) = ax.plot(s, inp.states[:, 2], color=PLAN, lw=2.2, zorder=5)
    handles.append((line, plan_label))
    ax.plot(s[-1], sc.goal_position[2], "*", color="#cc3311", ms=14, mec="k", zorder=6)
    handles.append((Line2D([], [], marker="*", color="#cc3311", mec="k", ls="", ms=12),
                    "goal depth"))
    ax.set_xlim(0.0, max(s[-1], 1.0))
    ax.set_ylim(low, top - 0.05 * (floor - top))
    ax.set_xlabel("distance along the ground track (m)")
    ax.set_ylabel("depth z (m)")
    ax.set_title("depth profile over the section along the ground track")
    ax.legend([h for h, _ in handles], [lab for _, lab in handles], loc="lower center",
              fontsize=8.5, ncol=3, framealpha=0.9)
