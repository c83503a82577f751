"""The seed paper's Table 2, its figures beside ours.

The paper's figures (Table 2 of Taheri & Adeli, "Comparison of the LRKP results in the
three scenarios"), copied here as facts: obstacle counts, total offspring vertices,
re-planned local paths and initial path cost for maze-like and narrow-passage
(scenario 1), unknown-static (scenario 2) and dynamic (scenario 3).  The text of the
paper's table is partly illegible in our copy; where it gives two readings (re-planned
paths of scenario 2: 5 or 3) the legible one (5) is used.  The paper does not state the
unit of "initial path cost".

Ours: obstacle counts from our scenario files (reconstructions of the paper's layouts,
not the paper's own: the counts match, the shapes and positions are ours); offspring
vertices: the median over seeds of RKP's tree when it reached the goal; re-planned
local paths: the median over the seeds' missions (none for the static scenarios,
which hide nothing to re-plan around); initial path cost: the median length (m) of
RKP's first path, and its waypoints (tree vertices along it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.harness.missions import MISSION
from bench.harness.records import Record
from rksp.planner.core.scenario import Scenario

#: Table 2 of the seed paper, per scenario
PAPER: dict[str, dict[str, float]] = {
    "maze-like": {"known": 79, "unknown": 0, "moving": 0, "vertices": 8849, "replanned": 0,
                  "cost": 48},
    "narrow-passage": {"known": 68, "unknown": 0, "moving": 0, "vertices": 6325,
                       "replanned": 0, "cost": 32},
    "unknown-static": {"known": 94, "unknown": 3, "moving": 0, "vertices": 1257,
                       "replanned": 5, "cost": 75},
    "dynamic": {"known": 109, "unknown": 0, "moving": 5, "vertices": 2131, "replanned": 2,
                "cost": 73},
}
ROWS = (("known", "static known obstacles"), ("unknown", "static unknown obstacles"),
        ("moving", "unknown moving obstacles"), ("vertices", "total offspring vertices"),
        ("replanned", "re-planned local paths"), ("cost", "initial path cost"))


@dataclass(frozen=True)
class Table2Row:
    """One row: its label and, per scenario, (ours, the paper's) as text."""

    label: str
    values: dict[str, tuple[str, str]]


def _median(values: list[float]) -> float | None:
    return float(np.median(values)) if values else None


def _ours(key: str, scenario: Scenario, runs: list[Record]) -> str:
    if key == "known":
        return str(len(scenario.obstacles))
    if key == "unknown":
        return str(len(scenario.unknown_obstacles))
    if key == "moving":
        return str(len(scenario.moving_obstacles))
    rkp = [r for r in runs if r.planner == "RKP" and r.verified]
    if key == "vertices":
        median = _median([float(r.vertices) for r in rkp if r.vertices is not None])
        return "-" if median is None else f"{median:.0f}"
    if key == "replanned":
        if not scenario.unknown_obstacles and not scenario.moving_obstacles:
            return "0 (nothing hidden)"
        flown = [float(r.replanned_local_paths) for r in runs
                 if r.planner == MISSION and r.replanned_local_paths is not None]
        median = _median(flown)
        return "-" if median is None else f"{median:.0f} ({len(flown)} missions)"
    length = _median([r.length_m for r in rkp if r.length_m is not None])
    points = _median([float(r.waypoints) for r in rkp if r.waypoints is not None])
    if length is None:
        return "-"
    return f"{length:.0f} m" + ("" if points is None else f", {points:.0f} waypoints")


def table2(scenarios: dict[str, Scenario], records: list[Record]) -> list[Table2Row]:
    """The rows of Table 2 over ``scenarios`` (those of the paper among them, in the
    paper's order), ours beside the paper's."""
    names = [n for n in PAPER if n in scenarios]
    rows = []
    for key, label in ROWS:
        values = {n: (_ours(key, scenarios[n], [r for r in records if r.scenario == n]),
                      f"{PAPER[n][key]:g}") for n in names}
        rows.append(Table2Row(label, values))
    return rows


def markdown(rows: list[Table2Row]) -> str:
    """The rows as a markdown table: one column per scenario, "ours / paper"."""
    if not rows or not rows[0].values:
        return "(no Table 2 scenario in this run)\n"
    names = list(rows[0].values)
    lines = ["| figure | " + " | ".join(f"{n}: ours / paper" for n in names) + " |",
             "|---" * (len(names) + 1) + "|"]
    for row in rows:
        lines.append(f"| {row.label} | "
                     + " | ".join(f"{ours} / {paper}" for ours, paper in row.values.values())
                     + " |")
    return "\n".join(lines) + "\n"
