"""The planning pipeline: RKP, then NPO pruning and refinement, as one call.

The caller creates the request's :class:`~rksp.planner.core.deadline.Deadline`
once, from its budget; every stage gets that deadline: RKP may use all of it,
pruning stops at it with the best path so far, and the refinement (capped at
``refine_budget`` s, when given) ends ``OUT_OF_TIME`` once it has passed.  An
unrefined plan is the pruned path, and its :class:`PlanResult` says why
(a :class:`~rksp.planner.core.outcome.RefineStatus`), never silently.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rksp.dynamics.simulator import NX, ClosedLoopSimulator
from rksp.dynamics.state import PSI
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.energy import energy_figures, in_water
from rksp.planner.core.flyability import FlyabilityReport, check_flyable
from rksp.planner.core.objective import Objective
from rksp.planner.core.outcome import PlanStatus, RefineStatus
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.trajectory import PathFigures, Trajectory, Waypoints, json_value
from rksp.planner.npo.prune import PrunedPath, PruneStats, prune
from rksp.planner.npo.refine import Refinement, RefineStats
from rksp.planner.npo.refine import refine as refine_path
from rksp.planner.rkp.planner import RKPlanner, RKPProgress, RKPResult, RKPSettings, RKPStats


@dataclass(frozen=True)
class PlanTimings:
    """Wall times (s) of the stages (None for a stage that did not run) and of the call."""

    rkp_s: float
    prune_s: float | None
    build_s: float | None
    solve_s: float | None
    total_s: float


@dataclass(frozen=True)
class PlanStats:
    """Figures of a planning call, the same fields however it ended (None where a stage
    did not run): RKP's, the pruning's and the refinement's own; the figures of the RKP,
    pruned and refined paths; the timings; and those of the plan returned, with the
    flyability check of its every sample (:mod:`rksp.planner.core.flyability`), the
    objective, and the returned plan's energy, speed and arrival figures
    (:mod:`rksp.planner.core.energy`; ``arrives_by_deadline`` None without a deadline)."""

    rkp: RKPStats
    pruning: PruneStats | None
    refinement: RefineStats
    rkp_path: PathFigures | None
    pruned: PathFigures | None
    refined: PathFigures | None
    timings: PlanTimings
    path_length_m: float | None
    duration_s: float | None
    waypoints: int | None
    flyability: FlyabilityReport | None
    objective: Objective
    energy_j: float | None
    propulsive_energy_j: float | None
    hotel_energy_j: float | None
    mean_speed_mps: float | None
    mean_water_speed_mps: float | None
    eta_s: float | None
    arrives_by_deadline: bool | None


@dataclass(frozen=True)
class PlanResult:
    """The outcome of :func:`plan`: what planning achieved (``status``; ``EXACT`` is the
    only success), what the refinement gave (``refinement``; anything but ``REFINED``
    means the trajectory is the unrefined path), the trajectory and waypoints (present
    for EXACT and APPROXIMATE), the figures, and the tree's branches for plots."""

    status: PlanStatus
    refinement: RefineStatus
    message: str
    trajectory: Trajectory | None
    waypoints: Waypoints | None
    stats: PlanStats
    tree_edges: tuple[np.ndarray, ...] = field(default=(), metadata={"json": False})

    def to_json(self) -> dict[str, Any]:
        """The shared format: ``{"status", "refinement", "message", "trajectory" (samples),
        "waypoints", "stats"}``."""
        return {
            "status": json_value(self.status),
            "refinement": json_value(self.refinement),
            "message": self.message,
            "trajectory": self.trajectory.to_samples() if self.trajectory is not None else [],
            "waypoints": self.waypoints.to_list() if self.waypoints is not None else [],
            "stats": json_value(self.stats),
        }


def _figures(problem: PlanningProblem, trajectory: Trajectory | None,
             waypoints: Waypoints | None) -> PathFigures | None:
    if trajectory is None:
        return None
    figures = PathFigures.of(trajectory, None if waypoints is None else len(waypoints.positions))
    energy = energy_figures(trajectory, problem.vehicle.hotel_power, problem.current)
    return dataclasses.replace(figures, energy_j=energy.energy_j,
                               mean_speed_mps=energy.mean_speed_mps)


def _energy_stats(problem: PlanningProblem, trajectory: Trajectory | None) -> dict[str, Any]:
    """The plan's energy, speed and arrival fields of :class:`PlanStats` (None without one)."""
    names = ("energy_j", "propulsive_energy_j", "hotel_energy_j", "mean_speed_mps",
             "mean_water_speed_mps", "eta_s")
    if trajectory is None:
        return dict.fromkeys((*names, "arrives_by_deadline"))
    energy = energy_figures(trajectory, problem.vehicle.hotel_power, problem.current)
    deadline = problem.objective.arrive_by_s
    return {**{name: getattr(energy, name) for name in names},
            "arrives_by_deadline": None if deadline is None else energy.eta_s <= deadline}


def _as_plan(path: PrunedPath, dt: float) -> tuple[Trajectory, Waypoints]:
    """The pruned flight as a trajectory (control step ``dt`` s) and its waypoints."""
    flight = path.flight
    states, controls = flight.states, flight.controls
    trajectory = Trajectory(dt * np.arange(len(states)), states,
                            np.vstack([controls, controls[-1:]]))
    times = np.concatenate([[0.0], dt * np.asarray(flight.capture_index[:-1])])
    return trajectory, Waypoints(path.waypoints, path.headings, times)


def _result(problem: PlanningProblem, rkp: RKPResult, started: float, refinement: Refinement,
            pruned: tuple[Trajectory, Waypoints, PruneStats] | None = None) -> PlanResult:
    """The plan: the refined trajectory, else the pruned path, else RKP's, checked for
    flyability; its stats assembled once from the stages that ran."""
    trajectory, waypoints = rkp.trajectory, rkp.waypoints
    pruning = None
    if pruned is not None:
        trajectory, waypoints, pruning = pruned
    trajectory, waypoints, refinement, report = _flyable_choice(problem, trajectory, waypoints,
                                                                refinement)
    if trajectory is not None:
        trajectory = in_water(trajectory, problem.current)
    stats = PlanStats(
        rkp=rkp.stats, pruning=pruning, refinement=refinement.stats,
        rkp_path=_figures(problem, rkp.trajectory, rkp.waypoints),
        pruned=None if pruned is None else _figures(problem, pruned[0], pruned[1]),
        refined=_figures(problem, refinement.trajectory, None),
        timings=PlanTimings(rkp.stats.planning_time_s,
                            None if pruning is None else pruning.time_s,
                            refinement.stats.build_s, refinement.stats.solve_s,
                            round(time.perf_counter() - started, 3)),
        path_length_m=None if trajectory is None else round(trajectory.length, 3),
        duration_s=None if trajectory is None else round(trajectory.duration, 3),
        waypoints=None if waypoints is None else len(waypoints.positions),
        flyability=report, objective=problem.objective, **_energy_stats(problem, trajectory))
    return PlanResult(rkp.status, refinement.status, rkp.message, trajectory, waypoints,
                      stats, rkp.tree_edges)


def _flyable_choice(problem: PlanningProblem, trajectory: Trajectory | None,
                    waypoints: Waypoints | None, refinement: Refinement
                    ) -> tuple[Trajectory | None, Waypoints | None, Refinement,
                               FlyabilityReport | None]:
    """The refined plan (its waypoints carried onto it) unless it breaks a limit that
    the unrefined ``trajectory`` keeps, in which case that one, with the refinement's
    outcome saying why (``CERTIFICATE_FAILED``); and the flyability of the choice."""
    if refinement.trajectory is None or waypoints is None:
        return (trajectory, waypoints, refinement,
                None if trajectory is None else check_flyable(trajectory, problem))
    report = check_flyable(refinement.trajectory, problem)
    if not report.passed and trajectory is not None:
        unrefined = check_flyable(trajectory, problem)
        if unrefined.passed:
            reason = f"the refined plan is not flyable: {report.reason}"
            stats = dataclasses.replace(refinement.stats, status=RefineStatus.CERTIFICATE_FAILED,
                                        reason=reason)
            return trajectory, waypoints, Refinement(RefineStatus.CERTIFICATE_FAILED, None,
                                                     stats), unrefined
    return (refinement.trajectory, _waypoints_on(refinement.trajectory, waypoints),
            refinement, report)


def _waypoints_on(trajectory: Trajectory, waypoints: Waypoints) -> Waypoints:
    """The pruned path's waypoints carried onto the refined ``trajectory``: each one is the
    refined sample nearest to it (in order along the plan), with that sample's position,
    yaw and time, so a waypoint's time is when the refined plan passes it."""
    positions = trajectory.states[:, :3]
    index, chosen = 0, []
    for point in waypoints.positions:
        index += int(np.argmin(np.linalg.norm(positions[index:] - point, axis=1)))
        chosen.append(index)
    at = np.asarray(chosen)
    return Waypoints(positions[at].copy(), trajectory.states[at, PSI].copy(),
                     trajectory.t[at].copy())


def _unrefined(status: RefineStatus, reason: str) -> Refinement:
    return Refinement(status, None, RefineStats(status, reason))


def plan(problem: PlanningProblem, settings: RKPSettings, deadline: Deadline,
         refine: bool = True, sim: ClosedLoopSimulator | None = None,
         refine_budget: float | None = None,
         on_first_path: Callable[[PlanResult], None] | None = None,
         progress: Callable[[RKPProgress], None] | None = None) -> PlanResult:
    """Plan with RKP within ``deadline`` and, unless ``refine`` is False, prune and refine
    the path with NPO (IPOPT capped at ``refine_budget`` s when given).

    The outcome is a status, never an exception: a non-EXACT RKP result is returned
    as it is (refinement ``NO_PATH``), ``refine=False`` gives RKP's path
    (``NOT_REQUESTED``), and an unrefined plan is the pruned path.  With refinement,
    ``on_first_path`` is called with RKP's exact path as a flyable plan (refinement
    ``NOT_REQUESTED``) before NPO starts: the anytime answer a vehicle may start on;
    ``progress`` is told how RKP's tree grows (:class:`RKPProgress`).
    """
    started = time.perf_counter()
    sim = sim or ClosedLoopSimulator(problem.vehicle, current=problem.current)
    rkp = RKPlanner(problem, settings, sim).solve(deadline, progress)
    if not rkp.status.is_success or rkp.trajectory is None or rkp.waypoints is None:
        return _result(problem, rkp, started, _unrefined(
            RefineStatus.NO_PATH, f"no exact path to refine: RKP gave {rkp.status.value}"))
    if not refine:
        return _result(problem, rkp, started, _unrefined(RefineStatus.NOT_REQUESTED,
                                                "the caller asked for no refinement"))
    if on_first_path is not None:
        on_first_path(_result(problem, rkp, started, _unrefined(
            RefineStatus.NOT_REQUESTED, "the first path, before NPO")))
    path, prune_stats = prune(problem, rkp.trajectory, rkp.waypoints, deadline)
    warm, waypoints = _as_plan(path, sim.dt)
    u_start = sim.initial_state(problem.start_state)[NX:NX + 3]
    refinement = refine_path(problem, warm, u_start, deadline.within(refine_budget))
    return _result(problem, rkp, started, refinement, (warm, waypoints, prune_stats))
