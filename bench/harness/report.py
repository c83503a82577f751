"""The markdown report (``report.md``) and the figures, from a results file.

The report: how the run was made (command, machine, code version, which peers ran and
how each kind is judged), the main table per scenario (success, time to the first
verified solution, length and duration with their ratios to the reference, vertices,
NPO's outcome), the ratios rksp / best peer, the seed's Table 2 beside ours, and the
cost curve.  Only the runs of the current plan (its scenarios, planners, seeds, budget
and code version) are shown.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bench.harness import figures
from bench.harness import scenarios as catalogue
from bench.harness.judge import SPACING
from bench.harness.missions import MISSION
from bench.harness.planners import PEERS, record_names
from bench.harness.records import Record, Results
from bench.harness.summary import Cell, cells, versus
from bench.harness.table2 import markdown, table2


def _f(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _row(c: Cell) -> str:
    refined = ""
    if c.refinements:
        refined = ", ".join(f"{k} {v}" for k, v in sorted(c.refinements.items()))
    return (f"| {c.scenario} | {c.planner} | {c.verified}/{c.runs}"
            + (f" ({c.unverified_solutions} failed the check)" if c.unverified_solutions else "")
            + f" | {_f(c.time_median_s)} | {_f(c.time_p90_s)} | {_f(c.length_median_m, 0)}"
            f" | {_f(c.length_ratio, 3)} | {_f(c.duration_median_s, 0)}"
            f" | {_f(c.duration_ratio, 3)} | {_f(c.vertices_median, 0)} | {refined} |")


MAIN_HEADER = ("| scenario | planner | verified | t first median s | t first p90 s"
               " | length m | length / ref | duration s | duration / ref | vertices"
               " | NPO |\n|---|---|---|---|---|---|---|---|---|---|---|")


def current_runs(results: Results) -> list[Record]:
    """The runs of the results' current plan (module docstring)."""
    plan: dict[str, Any] = results.meta.get("plan", {})
    version = results.meta.get("code_version")
    names = {n for p in plan.get("planners", ()) for n in record_names(p)} | {MISSION}
    return [r for r in results.runs
            if r.code_version == version and r.budget_s == plan.get("budget_s")
            and r.scenario in plan.get("scenarios", ()) and r.seed in plan.get("seeds", ())
            and r.planner in names]


def _peers_line(runs: list[Record]) -> str:
    kinds: dict[str, set[str]] = {}
    for r in runs:
        if r.planner in PEERS:
            kinds.setdefault(r.implementation, set()).add(r.planner)
    if not kinds:
        return "No OMPL peer ran."
    line = "OMPL peers ran as: " + "; ".join(f"{k} ({', '.join(sorted(kinds[k]))})"
                                              for k in sorted(kinds)) + "."
    if any(k.startswith("ompl-cpp") for k in kinds):
        line += (" `ompl-cpp`: the C++ driver `bench/peers/build/rksp_ompl_peer` against"
                 " Debian's libompl-dev.")
    if any(k.startswith("ompl-python") for k in kinds):
        line += (" `ompl-python`: the fallback without the driver, OMPL's Python bindings"
                 " (PyPI `ompl`) with Python callbacks, several times slower than the"
                 " driver (its times are not the C++ driver's); it constructs RRT, KPIECE1"
                 " and EST on the kinematic model only, so SST, PDST and the closed-loop"
                 " peers are failed records that say so.")
    return line


def _header(results: Results, runs: list[Record]) -> list[str]:
    meta, m = results.meta, results.meta.get("machine", {})
    plan = meta.get("plan", {})
    return [
        "# Benchmark report", "",
        f"Command: `{meta.get('command', 'python -m bench')}`; code version"
        f" `{meta.get('code_version')}`; {meta.get('started')} to {meta.get('finished')}.",
        f"Machine: {m.get('cpu')}, {m.get('cores')} cores, {m.get('memory_gib')} GiB,"
        f" {m.get('os')}, Python {m.get('python')}; load average at the start"
        f" {m.get('load_average')}, at the end {meta.get('load_average_end')}.",
        f"Budget: {plan.get('budget_s')} s per planning call (to the first solution);"
        f" NPO gets {plan.get('refine_budget_s')} s more; seeds {plan.get('seeds')}.", "",
        _peers_line(runs), "",
        "Judging: every planner's output goes through the project's flyability check"
        " (`rksp.planner.core.flyability`); a run counts (verified) only if it passes."
        " rksp's plans and the closed-loop peers' paths are trajectories of our vehicle and"
        " are checked as they are. The kinematic peers' paths are flown by our closed-loop"
        f" vehicle (line-of-sight guidance through their points every {SPACING:g} m) and"
        " that flight is checked: length and duration are the flight's.", "",
        "The reference is the shortest geometric path with clearance (grid A*, 2.5 m cells,"
        " shortened with exact checks; no turning radius): ratios are length / reference"
        " length and duration / (reference length / planning speed, 1.543 m/s).", ""]


def build_report(results: Results, out: Path) -> str:
    """Write ``report.md`` and the PNG figures into ``out``; returns the markdown."""
    runs = current_runs(results)
    table = cells(runs, results.references)
    plan = results.meta.get("plan", {})
    names = [n for n in plan.get("scenarios", ()) if any(r.scenario == n for r in runs)]
    planners = [n for p in plan.get("planners", ()) for n in record_names(p)]
    lines = _header(results, runs)
    lines += ["## Results", "", MAIN_HEADER]
    lines += [_row(table[(n, p)]) for n in names for p in [*planners, MISSION] if (n, p) in table]
    lines += ["", "## rksp / best peer", "",
              "| scenario | RKP time / fastest peer | fastest peer | RKP time / SST |"
              " RKP time / RRT | RKP+NPO length / shortest peer | shortest peer |",
              "|---|---|---|---|---|---|---|"]
    peers = [p for p in planners if p in PEERS]
    for n in names:
        v = versus(table, n, peers)
        sst, rrt = (versus(table, n, [p for p in peers if p.split("/")[0] == name])
                    for name in ("SST", "RRT"))
        lines.append(f"| {n} | {_f(v.time_ratio, 3)} | {v.time_peer or '-'}"
                     f" | {_f(sst.time_ratio, 3)} | {_f(rrt.time_ratio, 3)}"
                     f" | {_f(v.length_ratio, 3)} | {v.length_peer or '-'} |")
    lines += ["", "(peers count when at least half their runs are verified; SST and RRT: the"
              " faster of each one's two models, '-' where neither counts)", "",
              "## Table 2 of the seed paper, reproduced", "",
              markdown(table2({n: catalogue.problem(n).scenario for n in names}, runs)),
              "Our layouts are reconstructions of the paper's scenarios (the obstacle counts"
              " match; shapes and positions are ours), not the paper's own.", ""]
    lines += _figures(results, runs, table, names, planners, out)
    text = "\n".join(lines) + "\n"
    (out / "report.md").write_text(text)
    return text


def _figures(results: Results, runs: list[Record], table: dict[tuple[str, str], Cell],
             names: list[str], planners: list[str], out: Path) -> list[str]:
    lines = ["## Figures", "", "![time to first solution](time_to_first.png)", ""]
    figures.time_boxes(runs, names, planners, out / "time_to_first.png")
    for n in names:
        reference = (results.references.get(n) or {}).get("path") or []
        figures.paths_figure(catalogue.problem(n).scenario,
                             [r for r in runs if r.scenario == n], reference, planners,
                             out / f"paths-{n}.png")
        lines += [f"![paths on {n}](paths-{n}.png)", ""]
    counts = [k for k in catalogue.COST_CURVE if f"clutter-{k}" in names]
    if counts:
        figures.cost_curve(table, counts, planners, out / "cost_curve.png")
        lines += ["## Cost curve", "", "| obstacles | " + " | ".join(planners) + " |",
                  "|---" * (len(planners) + 1) + "|"]
        for k in counts:
            lines.append(f"| {k} | " + " | ".join(
                f"{c.verified}/{c.runs}, {_f(c.time_median_s)} s"
                if (c := table.get((f"clutter-{k}", p))) else "-" for p in planners) + " |")
        lines += ["", "![cost curve](cost_curve.png)", ""]
    return lines
