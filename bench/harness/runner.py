"""The benchmark run: every scenario, every planner one at a time, every seed; resumable.

For each scenario, the reference path first (:mod:`bench.harness.reference`; a
generated scenario without one is an error: its generator promised a corridor), then
each planner in turn over the seeds, one process at a time so their timings compare;
then, when asked, the Table 2 missions.  The results file is rewritten after every
run, and a run whose key it already holds is skipped (``fresh`` runs everything).
"""

from __future__ import annotations

import os
import platform
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench.harness import scenarios as catalogue
from bench.harness.missions import MISSION, MISSION_SCENARIOS, run_mission
from bench.harness.peers import driver
from bench.harness.peers_python import ompl_version
from bench.harness.planners import RKSP, record_names, run_ompl, run_rksp
from bench.harness.records import Record, Results, code_version
from bench.harness.reference import reference_path
from rksp.dynamics.simulator import ClosedLoopSimulator


@dataclass(frozen=True)
class RunPlan:
    """What to run: scenarios, planners (:func:`bench.harness.planners.select` names),
    seeds, the search budget and NPO's extra budget (s), and whether to fly the Table 2
    missions."""

    scenarios: tuple[str, ...]
    planners: tuple[str, ...]
    seeds: tuple[int, ...]
    budget_s: float
    refine_budget_s: float
    missions: bool

    def bound_s(self) -> float:
        """The longest the planning runs may take (s): every budget spent in full."""
        per_seed = sum(self.budget_s + (self.refine_budget_s if p == RKSP else 0.0)
                       for p in self.planners)
        runs = len(self.scenarios) * len(self.seeds) * per_seed
        flown = sum(name in self.scenarios for name in MISSION_SCENARIOS) * len(self.seeds)
        return runs + (flown * (self.budget_s + self.refine_budget_s + 60.0)
                       if self.missions else 0.0)


def machine() -> dict[str, Any]:
    """Where the figures come from: CPU, cores, memory, OS, Python, load."""
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
        memory = next(line.split()[1] for line in Path("/proc/meminfo").read_text().splitlines()
                      if line.startswith("MemTotal"))
        memory_gib = round(int(memory) / 2**20, 1)
    except (OSError, StopIteration):
        memory_gib = None
    return {"cpu": cpu, "cores": os.cpu_count(), "memory_gib": memory_gib,
            "os": platform.platform(), "python": platform.python_version(),
            "load_average": [round(v, 2) for v in os.getloadavg()]}


def _reference(name: str, results: Results, version: str,
               log: Callable[[str], None]) -> None:
    held = results.references.get(name)
    if held is not None and held.get("code_version") == version:
        return
    problem = catalogue.problem(name)
    reference = reference_path(problem)
    if reference is None:
        if catalogue.is_generated(name):
            raise RuntimeError(f"{name}: the grid finds no path: the generator broke its"
                               " promise of a corridor")
        results.references[name] = {"code_version": version, "length_m": None}
        log(f"{name}: no reference path on the grid")
        return
    results.references[name] = {
        "code_version": version, "length_m": reference.length_m,
        "duration_s": round(reference.duration_s, 3), "speed_mps": reference.speed_mps,
        "cell_m": reference.cell_m, "time_s": reference.time_s,
        "obstacles": len(problem.scenario.obstacles),
        "path": np.round(reference.path, 1).tolist()}
    log(f"{name}: reference {reference.length_m:.0f} m ({reference.time_s:.1f} s)")


def _log_line(r: Record) -> str:
    figures = (f"t={r.time_first_s:.2f} s, {r.length_m:.0f} m, {r.vertices} vertices"
               if r.verified and r.time_first_s is not None and r.length_m is not None
               else (r.reason or ""))
    return (f"{r.scenario:15} {r.planner:20} seed {r.seed}: "
            f"{'verified' if r.verified else 'FAILED  '} {figures}")[:200]


def run(plan: RunPlan, out: Path, fresh: bool = False,
        log: Callable[[str], None] = print) -> Results:
    """Run ``plan``, keeping the results in ``out/latest.json`` (module docstring)."""
    path = out / "latest.json"
    results = Results() if fresh else Results.load(path)
    version = code_version()
    # runs of another code version are never reused, and the report leaves them out
    results.runs = [r for r in results.runs if r.code_version == version]
    results.meta = {"code_version": version, "machine": machine(),
                    "plan": plan.__dict__, "ompl_driver": str(driver() or "not built"),
                    "ompl_python": ompl_version() or "not installed",
                    "started": time.strftime("%Y-%m-%d %H:%M:%S")}
    # once the driver is built, the runs the Python bindings made are run again by it
    built = driver() is not None
    done = {r.key for r in results.runs
            if not (built and r.implementation.startswith("ompl-python"))}
    workdir = Path(tempfile.mkdtemp(prefix="rksp-bench-"))
    for name in plan.scenarios:
        _reference(name, results, version, log)
        results.save(path)
        problem = catalogue.problem(name)
        sim = ClosedLoopSimulator(problem.vehicle, current=problem.current)
        for planner in plan.planners:
            for seed in plan.seeds:
                base = {"scenario": name, "seed": seed, "budget_s": plan.budget_s,
                        "code_version": version}
                keys = {(name, p, seed, plan.budget_s, version) for p in record_names(planner)}
                if keys <= done:
                    continue
                records = (run_rksp(problem, sim, seed, plan.budget_s, plan.refine_budget_s, base)
                           if planner == RKSP else
                           run_ompl(problem, planner, seed, plan.budget_s, workdir, base))
                results.add(records)
                results.save(path)
                for r in records:
                    log(_log_line(r))
        if plan.missions and name in MISSION_SCENARIOS:
            for seed in plan.seeds:
                if (name, MISSION, seed, plan.budget_s, version) in done:
                    continue
                base = {"scenario": name, "seed": seed, "budget_s": plan.budget_s,
                        "code_version": version}
                record = run_mission(problem, seed, plan.budget_s, plan.refine_budget_s, base)
                results.add([record])
                results.save(path)
                log(_log_line(record))
    results.meta["finished"] = time.strftime("%Y-%m-%d %H:%M:%S")
    results.meta["load_average_end"] = [round(v, 2) for v in os.getloadavg()]
    results.save(path)
    for f in workdir.iterdir():
        f.unlink()
    workdir.rmdir()
    return results
