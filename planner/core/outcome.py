"""How planning work ends: one vocabulary of status values (OMPL style).

Expected outcomes are values, never exceptions (those are for misuse only):

- :class:`PlanStatus`: what a planning call achieved (``EXACT`` is the only
  success);
- :class:`RefineStatus`: what NPO's refinement gave; anything but ``REFINED``
  names why the plan is the unrefined (pruned) path, the refinement fallback;
- :class:`ReplanStatus`: what a re-planning call did with the plan;
- :class:`Rejection`: a small typed "no", with a reason (and the status and
  request field it concerns, when there is one), where a stage gives no
  result.

The mission simulator, a client of the planner, has its own
(:class:`rksp.mission.flight.MissionStatus`).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum


class PlanStatus(StrEnum):
    """What a planning call achieved.

    ``EXACT`` is the only success: the trajectory ends inside the goal ball.
    ``APPROXIMATE`` returns the path to the vertex closest to the goal (its
    distance is reported) and is never a success.  ``TIMEOUT``: the budget ran
    out before the tree grew beyond its root.  The ``INVALID_*`` values
    reject a request before planning, with a message naming the field.
    """

    EXACT = "EXACT"
    APPROXIMATE = "APPROXIMATE"
    TIMEOUT = "TIMEOUT"
    INVALID_START = "INVALID_START"
    INVALID_GOAL = "INVALID_GOAL"
    INVALID_PROBLEM = "INVALID_PROBLEM"

    @property
    def is_success(self) -> bool:
        """True only for ``EXACT``."""
        return self is PlanStatus.EXACT


class RefineStatus(StrEnum):
    """What the refinement of a path gave.

    ``REFINED``: the optimised trajectory passed its certificate and is the plan.
    Every other value is a fallback to the unrefined path, named by its cause:
    ``NOT_REQUESTED`` (the caller asked for none), ``NO_PATH`` (no exact path to
    refine), ``OUT_OF_TIME`` (the deadline passed before or during a stage),
    ``SOLVER_FAILED`` (IPOPT did not converge), ``CERTIFICATE_FAILED`` (the flown
    optimum broke a limit or the clearance), ``TOO_LONG`` (a re-planned section
    longer than the re-planner's fixed solver sizes), ``JOIN_FAILED`` (a refined
    section that does not join the rest of the plan).
    """

    REFINED = "REFINED"
    NOT_REQUESTED = "NOT_REQUESTED"
    NO_PATH = "NO_PATH"
    OUT_OF_TIME = "OUT_OF_TIME"
    SOLVER_FAILED = "SOLVER_FAILED"
    CERTIFICATE_FAILED = "CERTIFICATE_FAILED"
    TOO_LONG = "TOO_LONG"
    JOIN_FAILED = "JOIN_FAILED"

    @property
    def is_refined(self) -> bool:
        """True only for ``REFINED``."""
        return self is RefineStatus.REFINED


class ReplanStatus(StrEnum):
    """Outcome of a re-planning call: the plan was still valid, was repaired, or could
    not be repaired safely (the fallback manoeuvre is returned)."""

    STILL_VALID = "STILL_VALID"
    REPLANNED = "REPLANNED"
    NO_SAFE_REPLAN = "NO_SAFE_REPLAN"


@dataclass(frozen=True)
class Rejection:
    """Why a stage gives no result: a ``reason``, with the ``status`` and the request
    ``field`` it concerns when there is one."""

    reason: str
    status: PlanStatus | None = None
    field: str | None = None

    @property
    def message(self) -> str:
        """The reason, prefixed with the field (``start.position: inside obstacle 'a'``)."""
        return f"{self.field}: {self.reason}" if self.field else self.reason

    def __str__(self) -> str:
        return self.message
