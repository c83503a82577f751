"""The planners of the benchmark and one run of each, as records.

- ``rksp``: one call of :func:`rksp.planner.pipeline.plan` gives two records: ``RKP``
  (its first path, handed on before NPO starts: the anytime answer) and ``RKP+NPO``
  (the plan returned: refined, or the pruned path with the refinement's reason).  RKP
  searches for at most the budget; NPO gets ``refine_budget`` s more.  A path found
  after the budget does not count (RKP may use what the refinement would have had).
- ``PLANNER/MODEL``: OMPL's control planner (SST, RRT, KPIECE1, EST, PDST) on the
  ``kinematic`` or the ``closed-loop`` model (:mod:`bench.harness.peers`; without the
  C++ driver, OMPL's Python bindings on the kinematic model,
  :mod:`bench.harness.peers_python`), within the budget, judged as
  :mod:`bench.harness.judge` says.

Every planner gets the same scenario, known obstacles, budget and seed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bench.harness.judge import Verdict, closed_loop_trajectory, fly_kinematic, judge
from bench.harness.peers import MODELS, PLANNERS, PeerError, driver, run_peer
from bench.harness.peers_python import python_label, run_python_peer
from bench.harness.records import Record
from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.pipeline import PlanResult, plan
from rksp.planner.rkp.planner import RKPSettings

RKSP = "rksp"
PEERS = tuple(f"{p}/{m}" for m in MODELS for p in PLANNERS)
ALL = (RKSP, *PEERS)
MODEL_NAMES = {"kinematic": "reduced kinematic (5 states), flown by our vehicle",
               "closed-loop": "our closed-loop 6-DOF vehicle (compiled step)"}
RKSP_MODEL = "our closed-loop 6-DOF vehicle (compiled step)"


def select(spec: str) -> list[str]:
    """The planners a comma-separated ``spec`` names: ``rksp``, ``ompl`` (every peer), a
    planner (both models: ``SST``), a model (every planner: ``kinematic``) or one peer
    (``SST/kinematic``); ``ValueError`` naming the unknown item."""
    chosen: list[str] = []
    for item in (s.strip() for s in spec.split(",") if s.strip()):
        if item in ("rksp", "RKP", "RKP+NPO"):
            names = [RKSP]
        elif item == "ompl":
            names = list(PEERS)
        elif item in PLANNERS:
            names = [f"{item}/{m}" for m in MODELS]
        elif item in MODELS:
            names = [f"{p}/{item}" for p in PLANNERS]
        elif item in PEERS:
            names = [item]
        else:
            raise ValueError(f"--planners: unknown planner {item!r} (rksp, ompl,"
                             f" {', '.join(PLANNERS)}, {', '.join(MODELS)} or PLANNER/MODEL)")
        chosen += [n for n in names if n not in chosen]
    return chosen


def record_names(name: str) -> tuple[str, ...]:
    """The planner names of the records a run of ``name`` gives."""
    return ("RKP", "RKP+NPO") if name == RKSP else (name,)


def path_points(positions: np.ndarray | None, spacing: float = 10.0) -> list[list[float]]:
    """Of ``positions`` (N, 3), those about every ``spacing`` m of arc (0.1 m resolution),
    the last one included."""
    if positions is None or len(positions) == 0:
        return []
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(positions, axis=0), axis=1))])
    marks = np.unique(np.r_[np.searchsorted(arc, np.arange(0.0, arc[-1], spacing)),
                            len(arc) - 1])
    return np.round(positions[marks], 1).tolist()


def _figures(verdict: Verdict) -> dict[str, Any]:
    t = verdict.trajectory
    return {"length_m": None if t is None else round(t.length, 3),
            "duration_s": None if t is None else round(t.duration, 3),
            "path": path_points(None if t is None else t.states[:, :3])}


def run_rksp(problem: PlanningProblem, sim: ClosedLoopSimulator, seed: int, budget_s: float,
             refine_budget_s: float, base: dict[str, Any]) -> list[Record]:
    """The ``rksp`` run: the ``RKP`` and ``RKP+NPO`` records (module docstring)."""
    first: list[PlanResult] = []
    result = plan(problem, RKPSettings(seed=seed), Deadline.after(budget_s + refine_budget_s),
                  refine=True, sim=sim, on_first_path=first.append)
    rkp = result.stats.rkp
    in_time = bool(first) and rkp.planning_time_s <= budget_s
    common = {**base, "implementation": "rksp", "model": RKSP_MODEL, "vertices": rkp.vertices,
              "time_first_s": round(rkp.planning_time_s, 4) if in_time else None}
    reason = None if in_time else (f"RKP: {result.status.value} ({result.message})" if not first
                                   else f"first path after {rkp.planning_time_s:.2f} s,"
                                   f" beyond the {budget_s:g} s budget")
    records = []
    for name, outcome in (("RKP", first[0] if first else None), ("RKP+NPO", result)):
        verdict = Verdict(None, None, reason)
        if in_time and outcome is not None and outcome.trajectory is not None:
            report = outcome.stats.flyability
            verdict = Verdict(outcome.trajectory, report,
                              None if report is not None and report.passed
                              else (report.reason if report else "no flyability report"))
        records.append(Record(
            **common, planner=name, solved=in_time, verified=in_time and verdict.verified,
            time_total_s=round(outcome.stats.timings.total_s, 4) if outcome else None,
            reason=verdict.reason, waypoints=outcome.stats.waypoints if outcome else None,
            refinement=result.refinement.value if name == "RKP+NPO" else None,
            **_figures(verdict)))
    return records


def run_ompl(problem: PlanningProblem, name: str, seed: int, budget_s: float, workdir: Path,
             base: dict[str, Any]) -> list[Record]:
    """A peer's run (module docstring) as one record; a driver failure is a record too,
    with its reason (never a silent gap).  Without the C++ driver the peer runs through
    OMPL's Python bindings (:mod:`bench.harness.peers_python`): ``implementation`` says
    which (``ompl-cpp`` or ``ompl-python``, with OMPL's version)."""
    planner, model = name.split("/")
    common = {**base, "planner": name, "model": MODEL_NAMES[model]}
    cpp = driver() is not None
    try:
        result = (run_peer(problem, planner, model, budget_s, seed, workdir) if cpp
                  else run_python_peer(problem, planner, model, budget_s, seed))
    except PeerError as err:
        return [Record(**common, implementation="ompl-cpp" if cpp else python_label(),
                       solved=False, verified=False,
                       reason=f"{'driver' if cpp else 'Python fallback'}: {err}")]
    common["implementation"] = f"{'ompl-cpp' if cpp else 'ompl-python'} {result.ompl_version}"
    if not result.solved:
        left = result.distance_to_goal_m
        return [Record(**common, solved=False, verified=False,
                       vertices=result.vertices, time_total_s=round(result.time_s, 4),
                       reason=f"no exact solution within {budget_s:g} s"
                       + (f" ({left:.1f} m short of the goal)" if left is not None else ""))]
    if model == "kinematic":
        verdict = fly_kinematic(result, problem)
        model_length = float(np.linalg.norm(np.diff(result.states[:, :3], axis=0), axis=1).sum())
    else:
        verdict = judge(closed_loop_trajectory(result, problem), problem)
        model_length = None
    return [Record(**common, solved=True, verified=verdict.verified,
                   time_first_s=round(result.time_s, 4), time_total_s=round(result.time_s, 4),
                   vertices=result.vertices, reason=verdict.reason,
                   model_length_m=None if model_length is None else round(model_length, 3),
                   **_figures(verdict))]

