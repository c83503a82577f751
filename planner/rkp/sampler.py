"""Where RKP's tree grows towards: the random state sampler (a part of the planner).

Samples are uniform in the planning bounds, with a goal bias: a share
``goal_bias`` of them is the goal centre, or, for a goal with a heading,
half of those the approach point ``APPROACH`` m before it (so the tree
arrives heading the right way).  Given hints (points a path likely passes,
e.g. LRK's detour points beside a conflict), a share ``hint_bias`` of the
other samples is drawn around them (normal, ``hint_spread`` m).  Without
hints the sequence of draws is exactly the plain one, so seeds keep their
meaning.  The random generator is the caller's (the paper's Mersenne
Twister, ``numpy.random.MT19937``).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from rksp.planner.core.problem import Goal

#: m before a headed goal that half of the goal samples aim at
APPROACH = 40.0


class GoalTarget(Enum):
    """Which goal target a goal-biased sample is."""

    CENTRE = "centre"
    APPROACH = "approach"


@dataclass(frozen=True)
class Sample:
    """A random target (3) m, and which goal target it is (None for other samples)."""

    point: np.ndarray
    goal_target: GoalTarget | None = None


class Sampler:
    """Goal-biased uniform sampling in a box, optionally biased towards hints.

    Parameters
    ----------
    bounds_min, bounds_max : (3,) m, the sampling box.
    goal : the goal region (its centre, and its approach point when it has a heading).
    goal_bias : probability of a goal sample.
    hints : (k, 3) m points to bias the sampling towards, or None.
    hint_bias : probability of a sample near a hint (when there are hints).
    hint_spread : m, standard deviation of a hint sample.
    """

    def __init__(self, bounds_min: np.ndarray, bounds_max: np.ndarray, goal: Goal,
                 goal_bias: float = 0.1, hints: np.ndarray | None = None,
                 hint_bias: float = 0.15, hint_spread: float = 5.0) -> None:
        self.bounds_min = np.asarray(bounds_min, dtype=float)
        self.bounds_max = np.asarray(bounds_max, dtype=float)
        self.goal = goal
        self.goal_bias = goal_bias
        self.hints = None if hints is None or len(hints) == 0 else np.asarray(hints, float)
        self.hint_bias = hint_bias
        self.hint_spread = hint_spread
        self._approach = goal.approach_point(APPROACH)

    def sample(self, rng: np.random.Generator) -> Sample:
        """The next random target."""
        if rng.random() < self.goal_bias:
            if self._approach is not None and rng.random() < 0.5:
                return Sample(self._approach.copy(), GoalTarget.APPROACH)
            return Sample(self.goal.position.copy(), GoalTarget.CENTRE)
        if self.hints is not None and rng.random() < self.hint_bias:
            centre = self.hints[rng.integers(len(self.hints))]
            return Sample(centre + rng.normal(0.0, self.hint_spread, 3))
        return Sample(rng.uniform(self.bounds_min, self.bounds_max))
