"""Array distances to spheres, yawed boxes and cylinders agree with FCL's, point by point."""

from __future__ import annotations

import numpy as np
import pytest

from rksp.planner.core.primitive_distance import INSIDE, VECTOR_LIMIT, PrimitiveDistance
from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.validity import ValidityChecker

FREE = np.full(3, np.inf)


def _map(count: int, seed: int = 0, velocity: float = 0.0) -> list[Obstacle]:
    """``count`` obstacles of the three shapes, of random sizes, poses and velocities."""
    rng = np.random.default_rng(seed)
    obstacles = []
    for i in range(count):
        centre, v = rng.uniform(-60.0, 60.0, 3), velocity * rng.normal(size=3)
        if i % 3 == 0:
            obstacles.append(Obstacle(f"s{i}", "sphere", centre, radius=rng.uniform(1, 9),
                                      velocity=v))
        elif i % 3 == 1:
            obstacles.append(Obstacle(f"b{i}", "box", centre, size=rng.uniform(1, 14, 3),
                                      yaw=rng.uniform(-np.pi, np.pi), velocity=v))
        else:
            obstacles.append(Obstacle(f"c{i}", "cylinder", centre, radius=rng.uniform(1, 7),
                                      height=rng.uniform(2, 25), velocity=v))
    return obstacles


@pytest.mark.parametrize("count", [1, 2, 3, 30])
def test_distances_agree_with_fcl_outside_and_inside(count: int) -> None:
    checker = ValidityChecker(_map(count), 1.0, -FREE, FREE)
    points = np.random.default_rng(1).uniform(-70.0, 70.0, (3000, 3))
    fcl = np.array([checker.distance(p) for p in points])
    ours = checker.distances(points)
    outside = fcl > 0.0
    # FCL measures to a probe sphere of 1e-9 m: the only difference outside
    assert np.abs(ours[outside] - fcl[outside]).max() < 1e-6
    assert (ours[~outside] == INSIDE).all() and (fcl[~outside] == INSIDE).all()
    assert (~outside).any() or count < 30      # the map's points reach inside some


def test_points_on_each_shape_s_surface_and_just_off_it() -> None:
    box = Obstacle("b", "box", np.array([5.0, 0.0, 0.0]), size=np.array([4.0, 2.0, 6.0]),
                   yaw=np.pi / 2)
    cylinder = Obstacle("c", "cylinder", np.zeros(3), radius=3.0, height=10.0)
    sphere = Obstacle("s", "sphere", np.zeros(3), radius=5.0)
    # the box's 4 m side is turned onto y: its face at y = 2, its top at z = 3
    assert PrimitiveDistance.of([box]).distances(np.array([[5.0, 2.5, 0.0], [5.0, 1.9, 0.0],
                                                           [5.0, 0.0, 4.0]])) == \
        pytest.approx([0.5, INSIDE, 1.0])
    assert PrimitiveDistance.of([cylinder]).distances(np.array(
        [[0.0, 4.0, 0.0], [0.0, 0.0, 6.0], [0.0, 7.0, 9.0], [0.0, 2.9, 4.9]])) == \
        pytest.approx([1.0, 1.0, np.sqrt(32.0), INSIDE])
    assert PrimitiveDistance.of([sphere]).distances(np.array([[0.0, 0.0, 5.0]]))[0] == INSIDE


def test_moving_obstacles_are_placed_at_the_checker_s_time() -> None:
    obstacles = _map(9, seed=3, velocity=0.5)
    checker = ValidityChecker(obstacles, 0.0, -FREE, FREE, t=40.0)
    points = np.random.default_rng(2).uniform(-70.0, 70.0, (500, 3))
    fcl = np.array([checker.distance(p) for p in points])
    assert np.abs(checker.distances(points) - fcl).max() < 1e-6


def test_empty_map_and_large_maps() -> None:
    assert ValidityChecker([], 1.0, -FREE, FREE).distances(np.zeros((10, 3))).tolist() == \
        [np.inf] * 10
    # beyond VECTOR_LIMIT the checker asks FCL point by point: the same answers
    big = ValidityChecker(_map(VECTOR_LIMIT + 1, seed=5), 1.0, -FREE, FREE)
    points = np.random.default_rng(4).uniform(-70.0, 70.0, (40, 3))
    assert big.distances(points).tolist() == [big.distance(p) for p in points]
    assert PrimitiveDistance.of(_map(VECTOR_LIMIT + 1, seed=5)).distances(points) == \
        pytest.approx(big.distances(points), abs=1e-6)
