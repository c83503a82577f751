"""The NLP's separating half-spaces: static ones, and moving ones that travel with T."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rksp.planner.core.scenario import parse_obstacle
from rksp.planner.core.validity import GROWTH, MovingObstacle
from rksp.planner.npo.corridor import HalfSpaces, interval_half_spaces

CLEARANCE = 2.5


def _nodes() -> np.ndarray:
    """A straight warm start along x at 30 m depth, 11 nodes over 100 m."""
    return np.column_stack([np.linspace(0.0, 100.0, 11), np.zeros(11), np.full(11, 30.0)])


def test_static_half_spaces_keep_every_admitted_point_clear() -> None:
    sphere = parse_obstacle({"id": "s", "type": "sphere", "center": [50.0, 12.0, 30.0],
                             "radius": 6.0}, "s")
    spaces = interval_half_spaces(_nodes(), [sphere], CLEARANCE, 2, 60.0)
    assert isinstance(spaces, HalfSpaces)
    assert spaces.normals.shape == (11, 4, 3) and spaces.offsets.shape == (11, 4)
    normals, offsets, drifts = spaces
    assert np.all(drifts == 0.0)
    rng = np.random.default_rng(1)
    for k in range(11):
        points = _nodes()[k] + rng.uniform(-25.0, 25.0, (4000, 3))
        admitted = np.all(points @ normals[k].T >= offsets[k], axis=1)
        assert admitted.any()
        distance = np.linalg.norm(points[admitted] - sphere.center, axis=1) - sphere.radius
        assert distance.min() >= CLEARANCE - 1e-9


def test_moving_half_spaces_keep_clear_at_each_node_time_whatever_the_final_time() -> None:
    raw = {"id": "m", "type": "sphere", "center": [40.0, -30.0, 30.0], "radius": 5.0,
           "velocity": [0.2, 0.5, 0.0]}
    moving = MovingObstacle(parse_obstacle(raw, "m", moving=True), stamp=10.0)
    t0, T0, n = 20.0, 70.0, 10
    normals, offsets, drifts = interval_half_spaces(_nodes(), [], CLEARANCE, 2, 60.0,
                                                    [moving], t0, T0)
    assert np.abs(drifts).max() > 0.0
    rng = np.random.default_rng(2)
    checked = 0
    for T in (0.7 * T0, T0, 1.3 * T0):
        for k in range(n + 1):
            points = _nodes()[k] + rng.uniform(-25.0, 25.0, (4000, 3))
            admitted = np.all(points @ normals[k].T - drifts[k] * T >= offsets[k], axis=1)
            t_k = t0 + k * T / n
            centre = moving.obstacle.center + moving.obstacle.velocity * (t_k - moving.stamp)
            distance = np.linalg.norm(points[admitted] - centre, axis=1) - moving.obstacle.radius
            assert np.all(distance >= CLEARANCE - 1e-9)
            checked += len(distance)
    assert checked > 10_000


def test_moving_half_spaces_include_the_prediction_growth() -> None:
    raw = {"id": "m", "type": "sphere", "center": [50.0, 15.0, 30.0], "radius": 5.0,
           "velocity": [0.0, 0.0, 0.0]}
    still = MovingObstacle(parse_obstacle(raw, "m", moving=True), stamp=0.0)
    static = parse_obstacle(raw, "m")
    t0, T0 = 100.0, 50.0
    _, grown, _ = interval_half_spaces(_nodes(), [], CLEARANCE, 1, 60.0, [still], t0, T0)
    _, plain, _ = interval_half_spaces(_nodes(), [static], CLEARANCE, 1, 60.0)
    # interval i's plane sits GROWTH * (its midpoint time - stamp) further out
    t_mid = t0 + (np.arange(10) + 0.5) * T0 / 10
    assert np.allclose(grown[1:, 0] - plain[1:, 0], GROWTH * t_mid)


def test_open_water_has_only_unused_slots_that_always_hold() -> None:
    spaces = HalfSpaces.open_water(10, 3)
    assert spaces.normals.shape == (11, 3, 3) and spaces.drifts.shape == (11, 3)
    assert np.all(spaces.normals == 0.0) and np.all(spaces.drifts == 0.0)
    # an unused slot: 0 . p - 0 T >= -1 for every p and T
    assert np.all(spaces.offsets == -1.0)
    empty = interval_half_spaces(_nodes(), [], CLEARANCE, 3, 60.0)
    assert all(np.array_equal(a, b) for a, b in zip(empty, HalfSpaces.open_water(10, 6),
                                                    strict=True))


def test_obstacles_out_of_reach_are_left_out_and_the_half_spaces_stay_the_same(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The bounding-sphere filter keeps every obstacle a node's half-space can come from:
    the half-spaces are those of all obstacles, on a map of 2,000 of the three shapes."""
    import rksp.planner.npo.corridor as corridor
    from tests.planner.core.test_primitive_distance import _map as random_map
    rng = np.random.default_rng(4)
    obstacles = [dataclasses.replace(ob, center=ob.center * 8.0) for ob in random_map(2000, 4)]
    nodes = np.cumsum(rng.normal(0.0, 6.0, (120, 3)), axis=0)
    filtered = corridor.half_spaces(nodes, obstacles, CLEARANCE, 3, 40.0)
    kept = corridor.within_reach(nodes, obstacles, 40.0)
    assert 0 < len(kept) < len(obstacles) // 4
    monkeypatch.setattr(corridor, "within_reach",
                        lambda points, obs, reach, shifts=None: np.arange(len(obs)))
    everything = corridor.half_spaces(nodes, obstacles, CLEARANCE, 3, 40.0)
    for got, want in zip(filtered, everything, strict=True):
        assert np.array_equal(got, want)
    assert (filtered[2] >= 0).sum() > 50                 # nodes near obstacles were asked
