"""RKP's sampler: goal bias, approach point of a headed goal, hints, the plain sequence."""

from __future__ import annotations

import math

import numpy as np

from rksp.planner.core.problem import Goal
from rksp.planner.rkp.sampler import APPROACH, GoalTarget, Sampler

LOW, HIGH = np.zeros(3), np.array([100.0, 200.0, 50.0])


def draws(sampler: Sampler, n: int, seed: int = 3) -> list:
    rng = np.random.Generator(np.random.MT19937(seed))
    return [sampler.sample(rng) for _ in range(n)]


def test_goal_bias_share_and_uniform_rest() -> None:
    goal = Goal(np.array([90.0, 190.0, 20.0]), 5.0)
    samples = draws(Sampler(LOW, HIGH, goal, goal_bias=0.2), 5000)
    at_goal = [s for s in samples if s.goal_target is GoalTarget.CENTRE]
    assert 0.18 < len(at_goal) / len(samples) < 0.22
    assert all(np.array_equal(s.point, goal.position) for s in at_goal)
    rest = np.array([s.point for s in samples if s.goal_target is None])
    assert (rest >= LOW).all() and (rest <= HIGH).all()
    assert np.allclose(rest.mean(axis=0), (LOW + HIGH) / 2, rtol=0.05)


def test_headed_goal_sends_half_the_goal_samples_to_the_approach_point() -> None:
    goal = Goal(np.array([90.0, 190.0, 20.0]), 5.0, heading=math.pi / 2)
    samples = draws(Sampler(LOW, HIGH, goal, goal_bias=0.3), 4000)
    approach = [s for s in samples if s.goal_target is GoalTarget.APPROACH]
    centre = [s for s in samples if s.goal_target is GoalTarget.CENTRE]
    assert 0.4 < len(approach) / (len(approach) + len(centre)) < 0.6
    assert np.allclose(approach[0].point, [90.0, 190.0 - APPROACH, 20.0])


def test_hints_attract_their_share_and_no_hints_keep_the_plain_sequence() -> None:
    goal = Goal(np.array([90.0, 190.0, 20.0]), 5.0)
    hint = np.array([[10.0, 10.0, 10.0]])
    hinted = np.array([s.point for s in draws(Sampler(LOW, HIGH, goal, 0.1, hint, 0.5), 4000)
                       if s.goal_target is None])
    near = np.linalg.norm(hinted - hint[0], axis=1) < 20.0
    assert near.mean() > 0.45
    plain = draws(Sampler(LOW, HIGH, goal, 0.1), 50)
    empty = draws(Sampler(LOW, HIGH, goal, 0.1, np.zeros((0, 3))), 50)
    assert all(np.array_equal(a.point, b.point) for a, b in zip(plain, empty, strict=True))
