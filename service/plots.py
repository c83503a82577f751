"""Figures of plans and missions, written as PNG files.

One figure per plan or mission, :data:`PLAN_SIZE_PX` or :data:`MISSION_SIZE_PX`
pixels: the top view on the left (:mod:`rksp.service.plot_top`) with its
legend under it, and on the right the depth profile over the section along the
ground track (:mod:`rksp.service.plot_profile`), for missions the sonar's view
over time, then attitude, Euler rates, fins, fin rates, thrust and thrust rate
with their limits (:mod:`rksp.service.plot_time`).

- :func:`plot_plan` and :func:`plot_mission` draw a result in hand;
- :func:`plot_file` draws a document file (:func:`plan_document`,
  :func:`mission_document`, or the plain JSON of a plan or mission with the
  scenario given), raising :class:`PlotError` on one it cannot plot.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from rksp.mission.flight import MissionResult
from rksp.planner.core.scenario import Scenario
from rksp.planner.pipeline import PlanResult
from rksp.service import plot_time
from rksp.service.plot_document import (
    mission_document,
    mission_plot_part,
    plan_document,
    plan_plot_part,
)
from rksp.service.plot_input import PlotError, PlotInput, plot_input
from rksp.service.plot_profile import draw_profile
from rksp.service.plot_sonar import Detection, detections
from rksp.service.plot_top import (
    draw_frame,
    draw_mission,
    draw_obstacles,
    draw_plan,
    draw_zoom,
    sections_by_replan,
)

__all__ = ["MISSION_SIZE_PX", "PLAN_SIZE_PX", "PlotError", "mission_document", "plan_document",
           "plot_file", "plot_mission", "plot_plan"]

DPI = 100
#: inches of the figures (at :data:`DPI`: the pixel sizes below)
PLAN_SIZE_IN, MISSION_SIZE_IN = (20.0, 12.0), (20.0, 14.0)
PLAN_SIZE_PX, MISSION_SIZE_PX = (2000, 1200), (2000, 1400)
#: the most close views of re-planned sections under a mission's top view
ZOOMS = 3


def _path_label(inp: PlotInput) -> str:
    if inp.kind == "mission":
        return "executed path"
    return {"REFINED": "refined path (NPO)", "NOT_REQUESTED": "RKP path (not refined)",
            "NO_PATH": "RKP path (goal not reached)"}.get(
        str(inp.refinement), f"pruned path (refinement {inp.refinement})")


def _number(value: Any) -> float | None:
    """A document's figure as a float, None when it is not a number."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value)


def _title(inp: PlotInput) -> str:
    st, name = inp.stats, inp.scenario.name
    if inp.kind == "mission":
        line = f"{name}: mission {inp.status}, {len(inp.replans)} re-plan calls"
        if (paths := _number(st.get("replanned_local_paths"))) is not None:
            line += f", {paths:.0f} local paths re-planned"
        line += f", {float(inp.t[-1]) if inp.has_path else 0.0:.0f} s flown"
        if (length := _number(st.get("path_cost_m"))) is not None:
            line += f", {length:.0f} m"
        return line
    line = f"{name}: plan {inp.status}"
    if inp.refinement:
        line += f", refinement {inp.refinement}"
    found = st.get("rkp")
    rkp: Mapping[str, Any] = found if isinstance(found, Mapping) else {}
    vertices, seconds = _number(rkp.get("vertices")), _number(rkp.get("planning_time_s"))
    if vertices is not None and seconds is not None:
        line += f"; RKP {vertices:.0f} vertices in {seconds:.1f} s"
    length, duration = _number(st.get("path_length_m")), _number(st.get("duration_s"))
    if length is not None and duration is not None:
        line += f"; plan {length:.0f} m, {duration:.0f} s"
    return line


def _top(fig: Any, cell: Any, inp: PlotInput, found: list[Detection]) -> None:
    """The top view with its legend under it, in the grid cell ``cell``."""
    zooms = [(r, sec) for r, sec in sections_by_replan(inp)
             if r is not None and r.status == "REPLANNED"][:ZOOMS]
    if zooms:
        grid = cell.subgridspec(3, 1, height_ratios=[6.0, 2.3, 1])
        row = grid[1].subgridspec(1, ZOOMS)
        for i, (replan, section) in enumerate(zooms):
            draw_zoom(fig.add_subplot(row[i]), inp, found, replan, section)
    else:
        grid = cell.subgridspec(2, 1, height_ratios=[7.0, 1])
    top = fig.add_subplot(grid[0])
    handles: list[tuple[Any, str]] = []
    draw_obstacles(top, inp, float(inp.t[-1]) if inp.has_path else 0.0, handles)
    if inp.kind == "plan":
        draw_plan(top, inp, _path_label(inp), handles)
    else:
        draw_mission(top, inp, found, handles)
    draw_frame(top, inp.scenario, handles)
    top.set_title("top view")
    legend = fig.add_subplot(grid[-1])
    legend.axis("off")
    legend.legend([h for h, _ in handles], [label for _, label in handles], loc="center",
                  ncol=2, fontsize=9.5, frameon=False)


def _panels(fig: Any, cell: Any, inp: PlotInput, found: list[Detection]) -> None:
    """The depth profile, the sonar's view (missions) and the six time panels."""
    rows = 4 if inp.kind == "plan" else 5
    grid = cell.subgridspec(rows, 2, height_ratios=[1.25] + [1] * (rows - 1))
    draw_profile(fig.add_subplot(grid[0, :]), inp, _path_label(inp))
    first = 1
    if inp.kind == "mission":
        plot_time.sonar_panel(fig.add_subplot(grid[1, :]), inp, found)
        first = 2
    panels = (plot_time.pitch_panel, plot_time.euler_rate_panel, plot_time.fin_panel,
              plot_time.fin_rate_panel, plot_time.thrust_panel, plot_time.thrust_rate_panel)
    for i, panel in enumerate(panels):
        panel(fig.add_subplot(grid[first + i // 2, i % 2]), inp)


def draw(inp: PlotInput) -> Any:
    """The figure of ``inp`` (a matplotlib Figure, drawn without pyplot)."""
    from matplotlib.figure import Figure

    size = PLAN_SIZE_IN if inp.kind == "plan" else MISSION_SIZE_IN
    fig = Figure(figsize=size, dpi=DPI, layout="constrained")
    grid = fig.add_gridspec(1, 2, width_ratios=[1.1, 1.0])
    found = detections(inp)
    _top(fig, grid[0], inp, found)
    if inp.has_path:
        _panels(fig, grid[1], inp, found)
    else:
        note = fig.add_subplot(grid[1])
        note.axis("off")
        note.text(0.5, 0.5, f"no trajectory: {inp.status}\n{inp.message}", ha="center",
                  va="center", wrap=True, fontsize=13)
    fig.suptitle(_title(inp), fontsize=14, weight="bold")
    return fig


def write(inp: PlotInput, path: Path) -> None:
    """Draw ``inp`` and write it to ``path`` as a PNG (its folders made)."""
    import matplotlib

    with matplotlib.rc_context({"font.size": 11, "axes.titlesize": 12, "axes.labelsize": 11,
                                "legend.fontsize": 9, "xtick.labelsize": 10,
                                "ytick.labelsize": 10}):
        fig = draw(inp)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=DPI, format="png")


def plan_input(scenario: Scenario, result: PlanResult) -> PlotInput:
    """What the figure of the plan ``result`` on ``scenario`` draws: its document's."""
    document = {**result.to_json(), "plot": plan_plot_part(scenario.goal_position, result)}
    return plot_input(document, scenario)


def mission_input(scenario: Scenario, mission: MissionResult) -> PlotInput:
    """What the figure of ``mission`` on ``scenario`` draws: its document's."""
    return plot_input({**mission.to_json(), "plot": mission_plot_part(mission)}, scenario)


def plot_plan(path: Path, scenario: Scenario, result: PlanResult) -> None:
    """Write the figure of the plan ``result`` on ``scenario`` to ``path`` (PNG)."""
    write(plan_input(scenario, result), path)


def plot_mission(path: Path, scenario: Scenario, mission: MissionResult) -> None:
    """Write the figure of the mission ``mission`` on ``scenario`` to ``path`` (PNG)."""
    write(mission_input(scenario, mission), path)


def plot_file(source: Path, output: Path, *,
              scenario: Mapping[str, Any] | None = None) -> None:
    """Write the figure of the plan or mission document ``source`` (JSON) to ``output``
    (PNG); ``scenario`` (the raw scenario) overrides or supplies the document's.

    Raises
    ------
    PlotError
        ``source`` unreadable or not JSON; a document that cannot be plotted (the
        field named: no scenario, neither a plan nor a mission, a malformed sample).
    """
    try:
        document = json.loads(Path(source).read_text(encoding="utf-8"))
    except OSError as err:
        raise PlotError("source", f"{source}: cannot be read ({err.strerror or err})") from None
    except ValueError as err:
        raise PlotError("source", f"{source}: not valid JSON ({err})") from None
    write(plot_input(document, scenario), output)
