"""The benchmark's PNG figures.

- ``time_to_first.png``: per scenario, box plots of the time to the first verified
  solution (s, log scale) of each planner, with its success count under its name;
- ``paths-<scenario>.png``: the top view (north up, east right) with the known
  obstacles, the reference path (dashed) and each planner's first verified path, and
  under it the depth along the track (depth down) with the same paths;
- ``cost_curve.png``: on the ``clutter-N`` scenarios, median time to the first
  verified solution and the success rate against the number of obstacles.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import PatchCollection
from matplotlib.patches import Circle, Patch, Polygon

from bench.harness.records import Record
from bench.harness.summary import Cell
from rksp.planner.core.scenario import Obstacle, Scenario

DPI = 100
COLOURS: tuple[tuple[float, ...], ...] = tuple(plt.get_cmap("tab20")(i / 20) for i in range(20))


def _colour(planners: list[str], name: str) -> tuple[float, ...]:
    return tuple(COLOURS[planners.index(name) % len(COLOURS)])


def time_boxes(records: list[Record], scenarios: list[str], planners: list[str],
               path: Path) -> None:
    """``time_to_first.png`` (module docstring)."""
    columns = min(3, len(scenarios))
    rows = math.ceil(len(scenarios) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(6.5 * columns, 4.2 * rows), squeeze=False)
    for ax, name in zip(axes.flat, scenarios, strict=False):
        data, labels = [], []
        for planner in (p for p in planners if p != "RKP+NPO"):   # its first path is RKP's
            runs = [r for r in records if r.scenario == name and r.planner == planner]
            if not runs:
                continue
            times = [r.time_first_s for r in runs if r.verified and r.time_first_s is not None]
            data.append(times or [math.nan])
            labels.append(f"{planner}\n{len(times)}/{len(runs)}")
        if data:
            ax.boxplot(data, showfliers=True, widths=0.6)
            ax.set_xticks(range(1, len(labels) + 1), labels, rotation=70, fontsize=7)
        ax.set_yscale("log")
        ax.set_ylabel("time to first verified solution (s)")
        ax.set_title(name)
        ax.grid(True, axis="y", alpha=0.3)
    for ax in list(axes.flat)[len(scenarios):]:
        ax.set_visible(False)
    fig.suptitle("time to the first solution that passed the flyability check"
                 " (verified runs / runs under each name)")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)


def _outline(o: Obstacle) -> np.ndarray | None:
    """Horizontal outline (n, 2) of a box in (east, north), m; None for round shapes."""
    if o.type != "box":
        return None
    cx, cy = o.center[0], o.center[1]
    sx, sy = o.size[0] / 2, o.size[1] / 2
    c, s = math.cos(o.yaw), math.sin(o.yaw)
    corners = [(cx + c * a - s * b, cy + s * a + c * b)
               for a, b in ((sx, sy), (-sx, sy), (-sx, -sy), (sx, -sy))]
    return np.array([(east, north) for north, east in corners])


def _obstacles(ax: plt.Axes, scenario: Scenario) -> None:
    patches: list[Patch] = []
    for o in scenario.obstacles:
        outline = _outline(o)
        if outline is not None:
            patches.append(Polygon(outline, closed=True))
        else:
            patches.append(Circle((o.center[1], o.center[0]), o.radius))
    ax.add_collection(PatchCollection(patches, facecolor="0.55", edgecolor="0.35",
                                      linewidth=0.3, label="known obstacles"))


def paths_figure(scenario: Scenario, records: list[Record], reference: list[list[float]],
                 planners: list[str], path: Path) -> None:
    """``paths-<scenario>.png`` (module docstring): each planner's first verified path."""
    fig, (top, side) = plt.subplots(2, 1, figsize=(10, 13), height_ratios=[3, 1])
    _obstacles(top, scenario)
    lines: list[tuple[str, np.ndarray, Any, str]] = []
    if reference:
        lines.append(("reference (geometric, A* + shortening)", np.asarray(reference), "k",
                      "--"))
    for planner in planners:
        runs = sorted((r for r in records if r.planner == planner and r.verified and r.path),
                      key=lambda r: r.seed)
        if runs:
            lines.append((f"{planner} (seed {runs[0].seed})", np.asarray(runs[0].path),
                          _colour(planners, planner), "-"))
    for label, xyz, colour, style in lines:
        top.plot(xyz[:, 1], xyz[:, 0], style, color=colour, linewidth=1.3, label=label)
        along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xyz[:, :2], axis=0),
                                                                axis=1))])
        side.plot(along, xyz[:, 2], style, color=colour, linewidth=1.1)
    s, g = scenario.start_position, scenario.goal_position
    top.plot(s[1], s[0], "o", color="tab:green", markersize=8, label="start")
    top.add_patch(Circle((g[1], g[0]), scenario.goal_radius, color="tab:red", alpha=0.6,
                         label=f"goal ball ({scenario.goal_radius:g} m)"))
    top.set_xlim(scenario.bounds_min[1], scenario.bounds_max[1])
    top.set_ylim(scenario.bounds_min[0], scenario.bounds_max[0])
    top.set_aspect("equal")
    top.set_xlabel("east y (m)")
    top.set_ylabel("north x (m)")
    top.set_title(f"{scenario.name}: {len(scenario.obstacles)} known obstacles;"
                  " first verified path of each planner")
    top.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    side.set_ylim(scenario.bounds_max[2], scenario.bounds_min[2])
    side.set_xlabel("distance along the horizontal track (m)")
    side.set_ylabel("depth z (m, down)")
    side.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)


def cost_curve(table: dict[tuple[str, str], Cell], counts: list[int], planners: list[str],
               path: Path) -> None:
    """``cost_curve.png`` (module docstring)."""
    fig, (times, rates) = plt.subplots(1, 2, figsize=(14, 5.5))
    for planner in planners:
        found = [(n, table[(f"clutter-{n}", planner)]) for n in counts
                 if (f"clutter-{n}", planner) in table]
        if not found:
            continue
        colour = _colour(planners, planner)
        n = [k for k, c in found if c.time_median_s is not None]
        times.plot(n, [c.time_median_s for k, c in found if c.time_median_s is not None], "o-",
                   color=colour, label=planner)
        rates.plot([k for k, _ in found], [100 * c.success_rate for _, c in found], "o-",
                   color=colour, label=planner)
    for ax in (times, rates):
        ax.set_xscale("log")
        ax.set_xlabel("random obstacles in 1000 x 1000 x 100 m")
        ax.grid(True, alpha=0.3)
    times.set_yscale("log")
    times.set_ylabel("median time to first verified solution (s)")
    rates.set_ylabel("verified runs (%)")
    rates.set_ylim(-5, 105)
    rates.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.suptitle("cost curve: the same extent with more obstacles")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
