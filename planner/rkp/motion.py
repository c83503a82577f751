"""Edge validity for RKP's steer (OMPL's motion validator), static and in space-time.

An edge is a simulated sequence of samples.  Against static obstacles and
the bounds, its valid prefix comes from the FCL checker's swept capsules
(:class:`rksp.planner.core.validity.ValidityChecker`); against moving
obstacles, each sample is checked at its own absolute time, the edge's
start time plus the edge's time, against the obstacles' predicted, grown
shapes (:mod:`rksp.planner.core.validity`).  A plan's tree uses only the
static part; LRK's local trees add the moving obstacles.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rksp.planner.core.validity import MovingObstacle, ValidityChecker, first_conflict


class MotionValidator:
    """The validity of edges against ``checker``'s obstacles and bounds and, at the
    samples' times, against ``moving`` obstacles (kept ``checker.clearance`` away)."""

    def __init__(self, checker: ValidityChecker, moving: Sequence[MovingObstacle] = ()
                 ) -> None:
        self.checker = checker
        self.moving = tuple(moving)

    def static_prefix(self, positions: np.ndarray) -> int:
        """How many leading samples (N, 3) m are valid for the static checker."""
        return self.checker.valid_prefix(positions)

    def first_moving_conflict(self, t: np.ndarray, positions: np.ndarray) -> int | None:
        """Index of the first sample (absolute times ``t`` (N,) s, positions (N, 3) m)
        within clearance of a moving obstacle, None when clear (or none are known)."""
        if not self.moving:
            return None
        meet = first_conflict(t, positions, self.moving, self.checker.clearance)
        return None if meet is None else meet.first
