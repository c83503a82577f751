"""NPO for a re-planned section: the multiple-shooting refinement of one local path.

The section LRK spliced in (LS to its end in the local goal ball, or to the
mission's goal) is the warm start of the same OCP as a whole plan
(:func:`rksp.planner.npo.refine.refine`): the start is the state at LS with its actuator
positions, the goal a ball of ``SECTION_GOAL_RADIUS`` around the section's
end (or the mission's goal ball), the obstacles the known static ones.
Its node count is one of ``SECTION_NODES`` so that the few solvers a
re-planner needs are built once (:func:`prepare`) rather than per call.
Moving obstacles enter the OCP as half-spaces that move with them
(:func:`rksp.planner.npo.corridor.interval_half_spaces`); the refined section is
certified like a whole plan against the static ones, and the spliced plan is
checked afterwards, in space-time, against the moving ones.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from rksp.planner.core.deadline import Deadline
from rksp.planner.core.outcome import RefineStatus, Rejection
from rksp.planner.core.problem import Goal, PlanningProblem
from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import MovingObstacle, ValidityChecker
from rksp.planner.lrk.conflict import find_conflict
from rksp.planner.lrk.sections import SectionBuilder
from rksp.planner.lrk.update import SectionRefinement
from rksp.planner.npo.refine import NODE_SPACING, ocp_shape, refine
from rksp.planner.npo.solver_cache import ocp_for

SECTION_NODES = (12, 18, 24, 36)   # shooting intervals a section may get
SECTION_GOAL_RADIUS = 5.0      # m around the section's end
REFINE_MIN = 0.25              # s of budget left below which a section is not refined


def prepare(problem: PlanningProblem) -> None:
    """Build (once per process) the solvers of every section shape of ``problem``."""
    for n in SECTION_NODES:
        ocp_for(ocp_shape(problem, n))


def section_nodes(duration: float) -> int | None:
    """The node count for a section of ``duration`` s (intervals of at most
    ``NODE_SPACING`` s, as for a whole plan), or None when the largest count is too few."""
    for n in SECTION_NODES:
        if duration <= NODE_SPACING * n:
            return n
    return None


def refine_section(problem: PlanningProblem, section: Trajectory, static: list[Obstacle],
                   goal: Goal | None, deadline: Deadline,
                   moving: Sequence[MovingObstacle] = (), t0: float = 0.0,
                   actuators: np.ndarray | None = None
                   ) -> tuple[Trajectory | None, SectionRefinement]:
    """Refine ``section`` (its first state is LS, at ``t0`` s; the actuators at
    ``actuators`` before it, default its first control) towards ``goal`` (default: a
    ball of ``SECTION_GOAL_RADIUS`` around its end) by ``deadline``, clear of ``static``
    and, at the nodes' times, of ``moving``: the refined section (or None) and the
    refinement's figures, which name the outcome."""
    before = round(section.duration, 2)
    left = deadline.remaining()
    if left < REFINE_MIN:
        return None, SectionRefinement(RefineStatus.OUT_OF_TIME,
                                       f"{left:.2f} s of budget left (< {REFINE_MIN} s)",
                                       before)
    nodes = section_nodes(section.duration)
    if nodes is None:
        return None, SectionRefinement(RefineStatus.TOO_LONG,
                                       "section too long to refine in a re-plan", before)
    sc = problem.scenario
    target = goal or Goal(section.states[-1, :3].copy(), SECTION_GOAL_RADIUS)
    # a section ends at a local goal: the mission's arrival deadline is not its own
    local = dataclasses.replace(
        problem, objective=dataclasses.replace(problem.objective, arrive_by_s=None),
        scenario=dataclasses.replace(sc, obstacles=tuple(static), goal_position=target.position,
                                     goal_radius=target.radius),
        start_state=section.states[0].copy(),
        checker=ValidityChecker(static, sc.clearance, sc.bounds_min, sc.bounds_max))
    warm = Trajectory(section.t - section.t[0], section.states, section.controls)
    u_start = section.controls[0] if actuators is None else actuators
    result = refine(local, warm, u_start, deadline, nodes, moving, t0)
    stats = result.stats
    figures = SectionRefinement(
        result.status, stats.reason, before,
        round(result.trajectory.duration, 2) if result.trajectory is not None else None,
        nodes, stats.ipopt_return,
        None if stats.solve_s is None else round(1e3 * stats.solve_s, 1))
    return result.trajectory, figures


@dataclass(frozen=True)
class SplicedSection:
    """A re-planned section as it was spliced (its start time ``t0`` s, the actuators
    before it, how it was joined to the plan), kept to refine it once every conflict of
    a call is repaired and to join the refined one the same way."""

    section: Trajectory
    t0: float
    actuators: np.ndarray
    join: Callable[[Trajectory], Trajectory | Rejection]
    static: list[Obstacle]
    moving: Sequence[MovingObstacle]
    goal: Goal | None


def refine_spliced(problem: PlanningProblem, sections: SectionBuilder, spliced: SplicedSection,
                   plan: Trajectory, t_now: float, moving: Sequence[MovingObstacle],
                   deadline: Deadline
                   ) -> tuple[Trajectory, SectionRefinement, tuple[float, float] | None]:
    """``plan`` with ``spliced``'s section refined by ``deadline`` (:func:`refine_section`),
    if the refined one joins (checked in space-time: the OCP keeps clear of the moving
    obstacles at its nodes only), brings no conflict the plain one avoids, and its splice
    is flyable, or the plain one's is not either (the flyability check over the section
    and the way back onto the old plan).  Returns the plan to fly, the refinement's
    figures and, when the refined section is used, its time span (s)."""
    refined, figures = refine_section(problem, spliced.section, spliced.static, spliced.goal,
                                      deadline, spliced.moving, spliced.t0, spliced.actuators)
    if refined is None:
        return plan, figures, None
    better = spliced.join(refined)
    checker = sections.checker(spliced.static)
    if not isinstance(better, Rejection) and find_conflict(better, t_now, checker, moving) \
            and not find_conflict(plan, t_now, checker, moving):
        better = Rejection("it meets a conflict the plain section avoids")
    if not isinstance(better, Rejection):
        flaw = sections.unflyable(better, spliced.t0, refined.duration)
        if flaw is not None and sections.unflyable(plan, spliced.t0,
                                                   spliced.section.duration) is None:
            better = flaw
    if isinstance(better, Rejection):
        return plan, dataclasses.replace(figures, status=RefineStatus.JOIN_FAILED,
                                         reason=f"refined section: {better.reason}"), None
    return better, figures, (round(spliced.t0, 3), round(spliced.t0 + refined.duration, 3))
