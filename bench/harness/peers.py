"""OMPL's control planners as peers: the C++ driver in ``bench/peers`` run per planning call.

The harness writes the problem as the driver's text format (``bench/peers/src/problem.hpp``:
bounds, clearance, start, goal, limits, obstacles), runs ``rksp_ompl_peer`` with the
planner, the model, the budget and the seed, and reads its JSON result.  For the
``closed-loop`` model the driver loads the very C code our planner flies: the
closed-loop step of :mod:`rksp.dynamics.simulator` for the problem's vehicle and current,
compiled by :mod:`rksp.dynamics.compiled` into its cache (a cache hit when our simulator
compiled it already).  The driver is built by ``bench/peers/build.sh``;
``$RKSP_OMPL_PEER`` may name another build.
"""

from __future__ import annotations

import json
import os
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rksp.dynamics.compiled import shared_object
from rksp.dynamics.simulator import ClosedLoopSimulator, closed_loop_step
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.scenario import Obstacle

PLANNERS = ("SST", "RRT", "KPIECE1", "EST", "PDST")
MODELS = ("kinematic", "closed-loop")
BUILD = Path(__file__).resolve().parents[1] / "peers" / "build" / "rksp_ompl_peer"
#: s the driver may take beyond its budget (setup, the replay, writing the path)
GRACE_S = 30.0


class PeerError(RuntimeError):
    """The driver is missing, failed, or wrote something that is not its result."""


@dataclass(frozen=True)
class PeerResult:
    """What the driver reported: solved (exactly, within the budget), the wall time of
    OMPL's solve (s), the tree's vertices, the distance left to the goal (m) when
    unsolved, the samples (N, columns) ``dt`` s apart, and OMPL's version."""

    planner: str
    model: str
    solved: bool
    time_s: float
    vertices: int
    distance_to_goal_m: float | None
    dt: float
    columns: tuple[str, ...]
    states: np.ndarray
    ompl_version: str


def driver() -> Path | None:
    """The built driver (``$RKSP_OMPL_PEER`` first), or None when it is not built."""
    named = os.environ.get("RKSP_OMPL_PEER")
    path = Path(named) if named else BUILD
    return path if path.is_file() and os.access(path, os.X_OK) else None


def step_library(problem: PlanningProblem) -> tuple[Path, str, float]:
    """The compiled closed-loop step our simulator flies for ``problem``: the shared
    object, the function's name and its step (s)."""
    sim = ClosedLoopSimulator(problem.vehicle, current=problem.current)
    symbolic = closed_loop_step(sim.params, sim.gains, sim.dt, sim.substeps, "autopilot",
                                 sim.current)
    library = shared_object(symbolic)
    if library is None:
        raise PeerError("the closed-loop peer needs the compiled step: no C compiler")
    return library, symbolic.name(), sim.dt


def _obstacle_line(o: Obstacle) -> str:
    c = " ".join(f"{v:.6f}" for v in o.center)
    if o.type == "sphere":
        return f"sphere {c} {o.radius:.6f}"
    if o.type == "cylinder":
        return f"cylinder {c} {o.radius:.6f} {o.height:.6f}"
    size = " ".join(f"{v:.6f}" for v in o.size)
    return f"box {c} {size} {o.yaw:.9f}"


def problem_text(problem: PlanningProblem, closed_loop: bool) -> str:
    """The driver's problem file for ``problem`` (known static obstacles only, as every
    planner gets them); with ``closed_loop`` the start's 19 simulator states and the
    step library too."""
    sc, vehicle = problem.scenario, problem.vehicle
    numbers = lambda values: " ".join(f"{float(v):.9g}" for v in values)  # noqa: E731
    lines = ["rksp-peer-problem 1", f"# {sc.name}",
             f"bounds {numbers([*sc.bounds_min, *sc.bounds_max])}",
             f"clearance {sc.clearance:.9g}",
             f"start {numbers([*sc.start_position, sc.start_yaw, sc.start_pitch])}",
             f"goal {numbers([*sc.goal_position, sc.goal_radius])}",
             f"speed {vehicle.cruise_speed:.9g}",
             "limits " + numbers([vehicle.yaw_rate_max, vehicle.pitch_rate_max,
                                  vehicle.pitch_cmd_max]),
             "depth_margin 2"]
    if closed_loop:
        sim = ClosedLoopSimulator(problem.vehicle, current=problem.current)
        library, function, dt = step_library(problem)
        lines.append(f"start_closed_loop {numbers(sim.initial_state(problem.start_state))}")
        lines.append(f"step_library {library} {function} {dt:.9g}")
    lines += [_obstacle_line(o) for o in sc.obstacles]
    return "\n".join(lines) + "\n"


def run_peer(problem: PlanningProblem, planner: str, model: str, budget_s: float, seed: int,
             workdir: Path) -> PeerResult:
    """One planning call of OMPL's ``planner`` with ``model`` within ``budget_s`` s."""
    if planner not in PLANNERS:
        raise ValueError(f"planner: must be one of {', '.join(PLANNERS)}, got {planner!r}")
    if model not in MODELS:
        raise ValueError(f"model: must be one of {', '.join(MODELS)}, got {model!r}")
    binary = driver()
    if binary is None:
        raise PeerError(f"the OMPL peer driver is not built ({BUILD}): run bench/peers/build.sh")
    workdir.mkdir(parents=True, exist_ok=True)
    path = workdir / f"{problem.scenario.name}-{model}.peer"
    text = problem_text(problem, model == "closed-loop")
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
    command = [str(binary), "--problem", str(path), "--planner", planner, "--model", model,
               "--budget", f"{budget_s:g}", "--seed", str(seed)]
    try:
        done = subprocess.run(command, capture_output=True, text=True, check=False,
                              timeout=budget_s + GRACE_S)
    except subprocess.TimeoutExpired as err:
        raise PeerError(f"{' '.join(command)}: no answer within {budget_s + GRACE_S:g} s") from err
    if done.returncode != 0:
        raise PeerError(f"{' '.join(command)}: exit {done.returncode}:"
                        f" {done.stderr.strip()[-500:]}")
    try:
        out = json.loads(done.stdout)
    except json.JSONDecodeError as err:
        raise PeerError(f"the driver's output is not JSON ({err}): {done.stdout[:200]!r}") from err
    states = np.asarray(out["states"], dtype=float).reshape(-1, len(out["columns"]))
    return PeerResult(planner, model, bool(out["exact"]), float(out["time_s"]),
                      int(out["vertices"]), out["distance_to_goal_m"], float(out["dt"]),
                      tuple(out["columns"]), states, str(out["ompl_version"]))
