"""What a re-planning call takes and gives: obstacle updates, methods, figures, results.

A call's figures are one :class:`ReplanStats`, of the same shape whichever
way the call ended (absent parts are None), assembled once when it returns.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

from rksp.planner.core.deadline import Deadline
from rksp.planner.core.flyability import FlyabilityReport
from rksp.planner.core.outcome import RefineStatus, ReplanStatus
from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import MovingObstacle

__all__ = ["CallRecord", "ConflictFigures", "FallbackFigures", "FallbackManoeuvre",
           "MethodAttempt", "ObstacleUpdate", "RemainingConflict", "ReplanMethod",
           "ReplanResult", "ReplanStats", "ReplanStatus", "SectionRefinement",
           "updated_obstacles"]


class ReplanMethod(StrEnum):
    """The four methods of section 3.3 of the seed, and the safe fallback manoeuvre."""

    #: not a method of the seed: the detour beside the conflict flown by the autopilot,
    #: tried before the local trees (:mod:`rksp.planner.lrk.detour`)
    AUTOPILOT_DETOUR = "autopilot_detour"
    LOCAL_KINODYNAMIC_PLANNING = "local_kinodynamic_planning"
    LOCAL_TREE_PATH_EXTRACTION = "local_tree_path_extraction"
    REACTIVE_KINODYNAMIC_PLANNING = "reactive_kinodynamic_planning"
    REACTIVE_LOCAL_TREE_PATH_EXTRACTION = "reactive_local_tree_path_extraction"
    #: not a method of the seed: after methods 1-2 cannot rejoin the plan, a local tree
    #: from LS to the mission's goal over the whole bounds (the plan's rest given up)
    LOCAL_PLANNING_TO_GOAL = "local_planning_to_goal"
    FALLBACK = "fallback_manoeuvre"
    #: not a method of the seed: the plan's rest flown from the vehicle's measured state
    TRACK_BACK = "track_back_from_measured_state"


class FallbackManoeuvre(StrEnum):
    """The candidate manoeuvres of the safe fallback (:mod:`rksp.planner.lrk.fallback`)."""

    TURN_AWAY = "turn_away"
    TURN_OTHER_WAY = "turn_other_way"
    SLOW_AHEAD = "slow_ahead"
    CLIMB = "climb"
    DIVE = "dive"
    STOP = "stop"


@dataclass(frozen=True)
class ObstacleUpdate:
    """Static obstacles added or updated (by id), removed ids, and moving obstacles."""

    static: tuple[Obstacle, ...] = ()
    removed: tuple[str, ...] = ()
    moving: tuple[MovingObstacle, ...] = ()


@dataclass(frozen=True)
class MethodAttempt:
    """One method tried on a conflict: whether it gave a plan, else why not."""

    method: ReplanMethod
    succeeded: bool
    reason: str = ""


@dataclass(frozen=True)
class ConflictFigures:
    """The first conflict of a call: CP1, CP2, LS and LG as plan times (s), the time
    left before CP1 (s) and how many detour points bias the local trees."""

    cp1_t: float
    cp2_t: float
    time_to_conflict_s: float
    ls_t: float
    lg_t: float
    detour_points: int


@dataclass(frozen=True)
class RemainingConflict:
    """A conflict left on the repaired plan after the call's repairs (the mission
    re-plans on it): its CP1 as a plan time (s) and the time left before it (s)."""

    cp1_t: float
    time_to_conflict_s: float


@dataclass(frozen=True)
class SectionRefinement:
    """NPO on the re-planned section: its outcome, and durations before/after (s)."""

    status: RefineStatus
    reason: str
    before_s: float
    after_s: float | None = None
    nodes: int | None = None
    ipopt_return: str | None = None
    solve_ms: float | None = None


@dataclass(frozen=True)
class FallbackFigures:
    """The fallback returned: which manoeuvre, whether it is clear of every obstacle over
    its whole length (in space-time), else the time to its first conflict (s); its
    smallest sampled distance to an obstacle (m, None without obstacles or when not
    clear); how many of the candidates flown were clear; whether it keeps the pitch and
    Euler-rate limits (with the flyability check's 5 % tolerance on the rates)."""

    manoeuvre: FallbackManoeuvre
    clear: bool
    time_to_conflict_s: float | None
    min_clearance_m: float | None
    candidates_clear: int
    candidates: int
    within_limits: bool = True


@dataclass(frozen=True)
class ReplanStats:
    """A call's figures: latency of the whole call and time to the repaired plan (ms),
    the new section's time span (s), its refinement, the conflict repaired first, one
    left over, for a call that resumed a fallback the LS it planned from (s), and the
    fallback manoeuvre returned when no method repaired the conflict; and the flyability
    check of the whole plan returned (None when it is unchanged, STILL_VALID)."""

    latency_ms: float
    plan_ms: float | None = None
    section_t: tuple[float, float] | None = None
    refinement: SectionRefinement | None = None
    conflict: ConflictFigures | None = None
    remaining_conflict: RemainingConflict | None = None
    resumed_from_t: float | None = None
    fallback: FallbackFigures | None = None
    flyability: FlyabilityReport | None = None


@dataclass(frozen=True)
class ReplanResult:
    """The new plan (the old one for STILL_VALID), its version, the method that gave it
    (None for STILL_VALID), what was tried, and the figures."""

    status: ReplanStatus
    trajectory: Trajectory
    version: int
    method: ReplanMethod | None
    tried: tuple[MethodAttempt, ...]
    stats: ReplanStats


@dataclass
class CallRecord:
    """One re-planning call in progress: its deadline, the methods 1-2 share of it, and
    the figures gathered so far (mutable while the call runs, and private to it; frozen
    into :class:`ReplanStats` once, when it returns)."""

    deadline: Deadline
    local: Deadline
    plan_ms: float | None = None
    section_t: tuple[float, float] | None = None
    refinement: SectionRefinement | None = None
    flyability: FlyabilityReport | None = None
    pending: object = None     # the re-planner's last section, refined after the repairs

    def ms(self) -> float:
        """Milliseconds since the call's deadline was created."""
        return round(1e3 * self.deadline.elapsed(), 2)

    def stats(self, conflict: ConflictFigures | None = None,
              remaining: RemainingConflict | None = None,
              resumed_from_t: float | None = None,
              fallback: FallbackFigures | None = None) -> ReplanStats:
        """The call's figures, assembled once."""
        return ReplanStats(self.ms(), self.plan_ms, self.section_t, self.refinement,
                           conflict, remaining, resumed_from_t, fallback, self.flyability)



def updated_obstacles(known: Sequence[Obstacle], update: ObstacleUpdate) -> list[Obstacle]:
    """Known static obstacles with the update's additions, replacements and removals."""
    replaced = {ob.id for ob in update.static} | set(update.removed)
    return [ob for ob in known if ob.id not in replaced] + list(update.static)
