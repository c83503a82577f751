"""NPO refinement: the pruned path, optimised by multiple shooting and certified.

:func:`refine` samples the warm start at the shooting nodes, builds (or
takes from the cache) the OCP of that shape (:mod:`rksp.planner.npo.ocp`),
solves it within the request's deadline and flies the optimum through the
certificate (:mod:`rksp.planner.npo.certificate`).  Its outcome is a
:class:`~rksp.planner.core.outcome.RefineStatus`, never an exception:

- ``OUT_OF_TIME``: the deadline passed before the solver build, after it,
  during the solve (IPOPT interrupted) or before the certificate, or it left
  less time than a solver not built yet takes to build (which cannot be
  interrupted);
- ``SOLVER_FAILED``: IPOPT did not converge;
- ``CERTIFICATE_FAILED``: the flown optimum broke a limit (the reason says which);
- ``REFINED``: the certified flight is the trajectory.

Only a certified trajectory is ever returned; otherwise the caller keeps the
pruned path (the refinement fallback).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rksp.dynamics.tracking import track
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.outcome import RefineStatus
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import MovingObstacle
from rksp.planner.npo.certificate import Certificate, CertificateFigures, certify
from rksp.planner.npo.corridor import interval_half_spaces
from rksp.planner.npo.ocp import OCPShape, OCPSolution, OCPTerms, WarmStart
from rksp.planner.npo.solver_cache import build_estimate_s, ocp_for

NODE_SPACING = 5.0           # s, target shooting interval
#: the shooting-interval counts a plan may get (the nearest, in ratio, to one interval
#: per NODE_SPACING s): a few fixed shapes, so a worker can build their solvers once,
#: when it starts (:func:`warm_solvers`), instead of one new solver per plan
NODE_COUNTS = (10, 12, 16, 20, 24, 32, 40, 48, 64, 80, 96, 128, 160, 192, 256, 320, 384,
               480, 600)
SLOTS = 4                    # half-spaces per shooting interval (a node has 2 x SLOTS)
TRUST = 25.0                 # m per axis a node may move from the warm start
REACH = 60.0                 # m, obstacles nearer than this get a half-space (> TRUST * sqrt 3)
CLEARANCE_MARGIN = 0.5       # m added to the clearance in the NLP
SUBSTEPS = 4                 # RK4 steps per interval (1.25 s: roll mode well inside RK4 stability)


@dataclass(frozen=True)
class RefineStats:
    """Figures of a refinement, the same fields however it ended (None where a stage
    did not run): ``status`` and ``reason`` ("" when refined), IPOPT's return status
    (verbatim) and iterations, shooting ``nodes``, solver build and solve wall times (s),
    the time the deadline left when the refinement started (s, None without one), the
    certificate's figures, and the optimised final time (s) of a refined plan."""

    status: RefineStatus
    reason: str = ""
    ipopt_return: str | None = None
    ipopt_iterations: int | None = None
    nodes: int | None = None
    build_s: float | None = None
    solve_s: float | None = None
    wall_time_limit_s: float | None = None
    certificate: CertificateFigures | None = None
    optimised_duration_s: float | None = None


@dataclass(frozen=True)
class Refinement:
    """NPO's outcome: its status, the certified trajectory (None unless ``REFINED``), and
    its figures."""

    status: RefineStatus
    trajectory: Trajectory | None
    stats: RefineStats


def ocp_shape(problem: PlanningProblem, nodes: int, compiled_derivatives: bool = True
              ) -> OCPShape:
    """The OCP shape of ``problem`` with ``nodes`` intervals (its cost: the objective's;
    ``compiled_derivatives`` False: CasADi's automatic derivatives, for comparison)."""
    objective = problem.objective
    low, high = objective.speed_band(problem.vehicle)
    return OCPShape(problem.vehicle, nodes, 2 * SLOTS, SUBSTEPS, objective.minimises_energy,
                    problem.current, math.isfinite(low) or math.isfinite(high),
                    compiled_derivatives)


def ocp_terms(problem: PlanningProblem) -> OCPTerms:
    """The objective's terms of the OCP: its speed band, the hotel load, the reference
    power (hotel plus surge drag power at the planning speed, W) and the arrival deadline."""
    vehicle, objective = problem.vehicle, problem.objective
    low, high = objective.speed_band(vehicle)
    power_ref = vehicle.hotel_power - vehicle.Xuu * vehicle.cruise_speed**3
    return OCPTerms(low, high, vehicle.hotel_power, power_ref, objective.arrive_by_s)


def node_count(duration_s: float) -> int:
    """The shooting intervals of a path of ``duration_s`` s: the one of ``NODE_COUNTS``
    nearest (in ratio) to one interval per ``NODE_SPACING`` s (so intervals of 4.3-5.8 s
    between the smallest and the largest count)."""
    wanted = max(duration_s / NODE_SPACING, 1.0)
    return min(NODE_COUNTS, key=lambda n: abs(np.log(n / wanted)))


def warm_solvers(problem: PlanningProblem, counts: Sequence[int]) -> float:
    """Build (or find cached) the whole-plan solvers of ``problem``'s vehicle and
    objective for each of ``counts`` shooting intervals; the wall time it took (s)."""
    started = time.perf_counter()
    for n in counts:
        ocp_for(ocp_shape(problem, int(n)))
    return time.perf_counter() - started


def _warm_start(traj: Trajectory, nodes: int | None = None) -> WarmStart:
    """``traj`` sampled at ``nodes`` + 1 evenly spaced nodes (default:
    :func:`node_count`), each node's actuators the mean of the controls flown within
    half an interval of it."""
    T0 = traj.duration
    n = nodes or node_count(T0)
    times = np.linspace(0.0, T0, n + 1)
    index = np.clip(np.searchsorted(traj.t, times), 0, len(traj.t) - 1)
    edges = np.clip(np.searchsorted(traj.t, times + 0.5 * T0 / n), 1, len(traj.t))
    starts = np.concatenate([[0], edges[:-1]])
    actuators = np.array([traj.controls[a:max(b, a + 1)].mean(axis=0)
                          for a, b in zip(starts, edges, strict=True)])
    return WarmStart(traj.states[index], actuators, T0)


def _limit(deadline: Deadline) -> float | None:
    """The time (s) ``deadline`` leaves, rounded to ms; None for a deadline that never passes."""
    left = deadline.remaining()
    return None if math.isinf(left) else round(left, 3)


def _ended(status: RefineStatus, reason: str, limit: float | None, nodes: int | None = None,
           build_s: float | None = None, solution: OCPSolution | None = None,
           certificate: Certificate | None = None,
           trajectory: Trajectory | None = None) -> Refinement:
    """The refinement as it ended, its stats assembled from what ran."""
    stats = RefineStats(
        status=status, reason=reason,
        ipopt_return=None if solution is None else solution.ipopt_return,
        ipopt_iterations=None if solution is None else solution.iterations,
        nodes=nodes, build_s=None if build_s is None else round(build_s, 3),
        solve_s=None if solution is None else round(solution.solve_s, 3),
        wall_time_limit_s=limit,
        certificate=None if certificate is None else certificate.figures,
        optimised_duration_s=(round(solution.T, 3) if solution is not None
                              and status is RefineStatus.REFINED else None))
    return Refinement(status, trajectory, stats)


def refine(problem: PlanningProblem, warm: Trajectory, u_start: np.ndarray, deadline: Deadline,
           nodes: int | None = None, moving: Sequence[MovingObstacle] = (), t0: float = 0.0,
           compiled_derivatives: bool = True) -> Refinement:
    """Multiple-shooting refinement of ``warm`` (from ``problem``'s start, actuators at
    ``u_start``: rad, rad, N) within ``deadline``; see the module docstring.

    ``nodes``: shooting intervals (default: one per ``NODE_SPACING`` s, 10 to 600);
    ``moving``: obstacles kept clear of at the nodes' times, the start being at ``t0`` s
    (the certificate checks the static obstacles; moving ones are the caller's check);
    ``compiled_derivatives`` False: IPOPT gets CasADi's automatic derivatives instead
    (the reference ``bench.derivatives`` compares with).
    """
    limit = _limit(deadline)
    out_of_time = RefineStatus.OUT_OF_TIME
    if deadline.expired():
        return _ended(out_of_time, "the deadline passed before the solver build", limit)
    guess = _warm_start(warm, nodes)
    n = guess.nodes
    shape = ocp_shape(problem, n, compiled_derivatives)
    estimate = build_estimate_s(shape)
    if deadline.remaining() < estimate:
        # the build cannot be interrupted: started now, it would run past the deadline
        return _ended(out_of_time, f"too little time left to build the solver of {n}"
                      f" intervals (about {estimate:.1f} s)", limit, n)
    built = time.perf_counter()
    ocp = ocp_for(shape)
    build_s = time.perf_counter() - built
    if deadline.expired():
        return _ended(out_of_time, "the deadline passed during the solver build", limit, n,
                      build_s)
    sc = problem.scenario
    half_spaces = interval_half_spaces(guess.states[:, :3], sc.obstacles,
                                       sc.clearance + CLEARANCE_MARGIN, SLOTS, REACH, moving,
                                       t0, guess.T)
    solution = ocp.solve(problem.start_state, u_start, problem.goal,
                         (sc.bounds_min, sc.bounds_max), half_spaces, guess, deadline, TRUST,
                         ocp_terms(problem))
    if solution.interrupted:
        return _ended(out_of_time, f"the deadline stopped IPOPT after {solution.iterations}"
                      " iterations", limit, n, build_s, solution)
    if not solution.converged:
        return _ended(RefineStatus.SOLVER_FAILED,
                      f"IPOPT did not converge ({solution.ipopt_return})", limit, n, build_s,
                      solution)
    if deadline.expired():
        return _ended(out_of_time, "the deadline passed before the certificate", limit, n,
                      build_s, solution)
    flight = track(problem.vehicle, solution.states, solution.actuators, solution.T, u_start,
                   current=problem.current)
    certificate = certify(problem, flight)
    if not certificate.passed:
        return _ended(RefineStatus.CERTIFICATE_FAILED, str(certificate.reason), limit, n,
                      build_s, solution, certificate)
    controls = np.vstack([flight.controls, flight.controls[-1:]])
    return _ended(RefineStatus.REFINED, "", limit, n, build_s, solution, certificate,
                  Trajectory(flight.t, flight.states, controls))
