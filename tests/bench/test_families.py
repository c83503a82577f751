"""The generated scenarios: what each promises (counts, layout) and that each is solvable."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from bench.harness import scenarios as catalogue
from bench.harness.families import clutter, forest
from bench.harness.reference import reference_path
from rksp.planner.core.validity import ValidityChecker


def _min_distance(name: str, path: np.ndarray) -> float:
    sc = catalogue.problem(name).scenario
    checker = ValidityChecker(sc.obstacles, sc.clearance, sc.bounds_min, sc.bounds_max)
    dense = np.vstack([np.linspace(a, b, max(2, int(np.linalg.norm(b - a) / 0.5)))
                       for a, b in itertools.pairwise(path)])
    return min(checker.distance(q) for q in dense)


def test_generation_is_seeded() -> None:
    assert clutter(50, seed=3) == clutter(50, seed=3)
    assert clutter(50, seed=3) != clutter(50, seed=4)


@pytest.mark.parametrize("name", ["harbour", "ridge", "clutter-10", "clutter-100",
                                  "clutter-1000"])
def test_generated_scenario_is_valid_and_solvable(name: str) -> None:
    problem = catalogue.problem(name)
    reference = reference_path(problem)
    assert reference is not None, f"{name}: no corridor"
    assert _min_distance(name, reference.path) >= problem.scenario.clearance - 1e-6


def test_counts() -> None:
    assert [len(catalogue.problem(f"clutter-{n}").scenario.obstacles)
            for n in catalogue.COST_CURVE] == list(catalogue.COST_CURVE)
    assert 750 <= len(catalogue.problem("harbour").scenario.obstacles) <= 850


def test_ridge_is_passed_only_below_the_hanging_ridge() -> None:
    reference = reference_path(catalogue.problem("ridge"))
    assert reference is not None
    # the hanging ridge reaches 40 m: past it (x 480-520 m) the path is deeper than 42 m
    inside = np.linspace(reference.path[:-1], reference.path[1:], 50).reshape(-1, 3)
    under = inside[(inside[:, 0] > 480.0) & (inside[:, 0] < 520.0)]
    assert len(under) and under[:, 2].min() >= 42.0 - 1e-6


def test_forest_has_ten_thousand_pillars_and_a_wide_corridor() -> None:
    raw = forest()
    assert len(raw["obstacles"]) == 10_000
    pillars = np.array([o["center"] for o in raw["obstacles"]])
    gaps = np.linalg.norm(pillars[:, None, :2] - pillars[None, :400, :2], axis=2)
    nearest = np.sort(gaps, axis=0)[1]
    assert 7.0 <= np.median(nearest) <= 15.0
    # a corridor wider than the vehicle's turning circle: 2 x (2 + 15) m clear of pillars
    assert reference_path(catalogue.problem("forest"), extra_clearance=15.0) is not None
