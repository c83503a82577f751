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

:class:`GuidedSampler` adds a guide (:mod:`rksp.planner.rkp.guide`, a
geometric path to the goal): a share ``guide_bias`` of the samples that are
not the goal's is drawn around the guide's points just ahead of how far
along it the tree has come (the planner tells it each new vertex,
:meth:`Sampler.observe`), so the tree is pulled along the free way.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from rksp.planner.core.problem import Goal
from rksp.planner.rkp.guide import Guide

#: m before a headed goal that half of the goal samples aim at
APPROACH = 40.0
#: guide points behind and ahead of the tree's progress that guided samples aim at
#: (every SPACING_M = 10 m; a vertex is looked for up to 2 * GUIDE_AHEAD ahead, since an
#: edge flies up to a step past its target)
GUIDE_BEHIND, GUIDE_AHEAD = 5, 14
#: m: a vertex this near a guide point has come that far along the guide
GUIDE_REACH = 15.0
#: m, the least and most standard deviation of a guided sample about its guide point
#: (half the point's free room: its distance to obstacles beyond the clearance)
GUIDE_SPREAD = (5.0, 10.0)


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
        return self._goal_sample(rng) or self._other_sample(rng)

    def observe(self, point: np.ndarray) -> None:
        """Told each new vertex's position (m) of the tree (unused here)."""

    def _goal_sample(self, rng: np.random.Generator) -> Sample | None:
        if rng.random() < self.goal_bias:
            if self._approach is not None and rng.random() < 0.5:
                return Sample(self._approach.copy(), GoalTarget.APPROACH)
            return Sample(self.goal.position.copy(), GoalTarget.CENTRE)
        return None

    def _other_sample(self, rng: np.random.Generator) -> Sample:
        if self.hints is not None and rng.random() < self.hint_bias:
            centre = self.hints[rng.integers(len(self.hints))]
            return Sample(centre + rng.normal(0.0, self.hint_spread, 3))
        return Sample(rng.uniform(self.bounds_min, self.bounds_max))


class GuidedSampler(Sampler):
    """:class:`Sampler` (goal bias, uniform otherwise) with a share ``guide_bias`` of the
    non-goal samples drawn about the points of ``guide`` (module docstring), from
    ``GUIDE_BEHIND`` behind to ``GUIDE_AHEAD`` ahead of the furthest one a vertex has
    come within ``GUIDE_REACH`` m of; normal about the point, its standard deviation
    half the point's free ``room`` (k,) m (its distance to obstacles beyond the
    clearance) within ``GUIDE_SPREAD``; kept in the box."""

    def __init__(self, bounds_min: np.ndarray, bounds_max: np.ndarray, goal: Goal,
                 guide: Guide, room: np.ndarray, goal_bias: float = 0.1,
                 guide_bias: float = 0.5) -> None:
        super().__init__(bounds_min, bounds_max, goal, goal_bias)
        self.guide = guide
        #: m, each guide point's standard deviation
        self.spread = np.clip(0.5 * np.asarray(room, dtype=float), *GUIDE_SPREAD)
        self.guide_bias = guide_bias
        #: the furthest guide point a vertex has come near (index)
        self.progress = 0

    def observe(self, point: np.ndarray) -> None:
        ahead = self.guide.points[self.progress:self.progress + 2 * GUIDE_AHEAD]
        near = np.nonzero(np.linalg.norm(ahead - point[:3], axis=1) <= GUIDE_REACH)[0]
        if len(near):
            self.progress += int(near[-1])

    def _window_end(self) -> int:
        return min(self.progress + GUIDE_AHEAD, len(self.guide.points) - 1)

    def _other_sample(self, rng: np.random.Generator) -> Sample:
        if rng.random() < self.guide_bias:
            i = int(rng.integers(max(self.progress - GUIDE_BEHIND, 0), self._window_end() + 1))
            point = self.guide.points[i] + rng.normal(0.0, self.spread[i], 3)
            return Sample(np.clip(point, self.bounds_min, self.bounds_max))
        return super()._other_sample(rng)
