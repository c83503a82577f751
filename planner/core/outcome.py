"""Planning outcomes as status values (OMPL style); exceptions are for misuse only."""

from __future__ import annotations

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
    SOLVER_FAILED = "SOLVER_FAILED"

    @property
    def is_success(self) -> bool:
        """True only for ``EXACT``."""
        return self is PlanStatus.EXACT
