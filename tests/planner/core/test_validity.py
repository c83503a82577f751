"""FCL validity: clearance is exact (grazing paths), broad phase, bounds."""

from __future__ import annotations

import numpy as np
import pytest

from rksp.planner.core.scenario import parse_obstacle
from rksp.planner.core.validity import ValidityChecker
from tests.planner.core.test_primitive_distance import _map as random_map

CLEARANCE = 2.0
BOUNDS = (np.array([-500.0, -500.0, -500.0]), np.array([500.0, 500.0, 500.0]))


def _line(offset: float, axis_point: np.ndarray) -> np.ndarray:
    """A straight path along x through ``axis_point`` shifted by ``offset`` in y."""
    xs = np.linspace(-60.0, 60.0, 800)
    return np.column_stack([xs, np.full_like(xs, axis_point[1] + offset),
                            np.full_like(xs, axis_point[2])])


OBSTACLES = {
    # (obstacle, surface y at the path's height, point on the axis line)
    "sphere": ({"type": "sphere", "center": [0, 0, 0], "radius": 10.0}, 10.0),
    "box": ({"type": "box", "center": [0, 0, 0], "size": [20, 8, 6], "yaw": 0.0}, 4.0),
    "yawed box": ({"type": "box", "center": [0, 0, 0], "size": [8, 8, 6],
                   "yaw": np.pi / 4}, 4.0 * np.sqrt(2.0)),
    "cylinder": ({"type": "cylinder", "center": [0, 0, 0], "radius": 7.0, "height": 30.0}, 7.0),
}


@pytest.mark.parametrize("name", sorted(OBSTACLES))
@pytest.mark.parametrize(("margin", "valid"), [(-0.1, False), (0.1, True)])
def test_path_grazing_at_clearance(name: str, margin: float, valid: bool) -> None:
    raw, surface = OBSTACLES[name]
    checker = ValidityChecker([parse_obstacle(raw, name)], CLEARANCE, *BOUNDS)
    path = _line(surface + CLEARANCE + margin, np.zeros(3))
    assert (checker.valid_prefix(path) == len(path)) is valid


def test_valid_prefix_stops_before_the_obstacle() -> None:
    checker = ValidityChecker([parse_obstacle(OBSTACLES["sphere"][0], "s")], CLEARANCE, *BOUNDS)
    path = _line(0.0, np.zeros(3))
    n = checker.valid_prefix(path)
    assert 0 < n < len(path)
    distance = np.linalg.norm(path[:n], axis=1) - 10.0
    assert distance.min() >= CLEARANCE - 0.8  # last chord may reach into the margin
    assert np.linalg.norm(path[n]) - 10.0 < CLEARANCE + 0.8


def test_bounds_are_enforced() -> None:
    checker = ValidityChecker([], 0.0, np.zeros(3), np.full(3, 10.0))
    path = np.column_stack([np.linspace(1, 20, 100), np.full(100, 5.0), np.full(100, 5.0)])
    n = checker.valid_prefix(path)
    assert path[n - 1, 0] <= 10.0 < path[n, 0]
    assert not checker.point_valid(np.array([5.0, 5.0, 11.0]))


def test_point_distance_and_nearest() -> None:
    obs = [parse_obstacle({"id": "a", "type": "sphere", "center": [0, 0, 0], "radius": 1},
                          "a"),
           parse_obstacle({"id": "b", "type": "sphere", "center": [10, 0, 0], "radius": 1},
                          "b")]
    checker = ValidityChecker(obs, 1.0, *BOUNDS)
    assert checker.distance(np.array([7.0, 0, 0])) == pytest.approx(2.0, abs=1e-6)
    assert checker.nearest_obstacle(np.array([7.0, 0, 0])) == "b"
    assert checker.point_valid(np.array([5.0, 0, 0]))
    assert not checker.point_valid(np.array([8.5, 0, 0]))


def test_long_paths_on_small_maps_get_the_same_prefix_by_distances_as_by_capsules(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The small-map pass (distances at the coarse marks, 1-Lipschitz) and the coarse FCL
    capsules find the same first invalid sample on smooth random paths."""
    import rksp.planner.core.validity as validity
    rng = np.random.default_rng(0)
    conflicts = 0
    for k in range(60):
        checker = ValidityChecker(random_map(80, seed=k), 1.5, *BOUNDS)
        heading = np.cumsum(rng.normal(0.0, 0.03, 800)) + rng.uniform(0.0, 2 * np.pi)
        climb = np.clip(np.cumsum(rng.normal(0.0, 0.002, 800)), -0.3, 0.3)
        steps = 0.15 * np.column_stack([np.cos(heading), np.sin(heading), climb])
        path = rng.uniform(-50.0, 50.0, 3) + np.cumsum(steps, axis=0)
        by_distances = checker.valid_prefix(path)
        with monkeypatch.context() as patch:
            patch.setattr(validity, "VECTOR_LIMIT", -1)     # every map "large": capsules
            assert checker.valid_prefix(path) == by_distances
        conflicts += by_distances < len(path)
    assert 10 <= conflicts <= 50                            # both kinds of path were asked


def test_points_valid_is_point_valid_for_each_point() -> None:
    rng = np.random.default_rng(3)
    checker = ValidityChecker(random_map(12, seed=3), 2.0, np.full(3, -55.0), np.full(3, 55.0))
    points = rng.uniform(-60.0, 60.0, (400, 3))
    assert checker.points_valid(points).tolist() == [checker.point_valid(p) for p in points]
