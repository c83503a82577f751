"""The reachability check against the current: the downstream cone of a uniform
current, bands that block or can be crossed, layers to dive under, the fast path, its
speed, and that it never refutes the end of a trajectory actually flown."""

from __future__ import annotations

import time

import numpy as np
import pytest

from rksp.dynamics.current import CurrentField, DepthProfile, GriddedCurrent, UniformCurrent
from rksp.dynamics.state import Expr
from rksp.planner.core.reachability import goal_reachable, separating_direction

LOW, HIGH = np.array([-300.0, -300.0, 0.0]), np.array([300.0, 300.0, 60.0])
START = np.array([0.0, 0.0, 30.0])
NORTH_3 = UniformCurrent((3.0, 0.0, 0.0))
FLOOD_REASON = "between the start and the goal"
CONE_REASON = "wherever the vehicle can get"


def _bearing(degrees: float, distance: float = 100.0) -> np.ndarray:
    angle = np.radians(degrees)
    return START + distance * np.array([np.cos(angle), np.sin(angle), 0.0])


def _band(north_speed: float, east_speed: float, gap: tuple[float, float] | None = None
          ) -> GriddedCurrent:
    """Still water over [0, 400] m x [0, 400] m but for a band 150-250 m north, flowing
    with (north_speed, east_speed) m/s, still again over the east range ``gap``."""
    north, east = np.arange(0.0, 401.0, 10.0), np.arange(0.0, 401.0, 10.0)
    values = np.zeros((len(north), len(east), 2, 3))
    band = (north >= 150.0) & (north <= 250.0)
    values[band, :, :, 0], values[band, :, :, 1] = north_speed, east_speed
    if gap is not None:
        opening = (east >= gap[0]) & (east <= gap[1])
        values[np.ix_(band, opening)] = 0.0
    return GriddedCurrent((0.0, 0.0, 0.0), (10.0, 10.0, 40.0), values.shape[:3], values)


BAND_START, BAND_GOAL = np.array([50.0, 100.0, 20.0]), np.array([350.0, 100.0, 20.0])


def test_downstream_goal_reachable_upstream_goal_not() -> None:
    assert goal_reachable(NORTH_3, START, _bearing(0.0), LOW, HIGH, 2.0) == (True, "")
    reachable, reason = goal_reachable(NORTH_3, START, _bearing(180.0), LOW, HIGH, 2.0)
    assert not reachable
    assert reason == ("the goal is unreachable: the current (up to 3 m/s) is stronger than "
                      "the vehicle's 2 m/s through the water between the start and the goal")


@pytest.mark.parametrize(("degrees", "reachable"), [
    (30.0, True), (40.0, True), (-40.0, True), (45.0, False), (-45.0, False), (90.0, False),
])
def test_only_the_downstream_cone_of_a_stronger_current_is_reachable(degrees: float,
                                                                     reachable: bool) -> None:
    """Half-angle asin(2 / 3) = 41.8 deg: at 45 deg off the current the vehicle drifts
    off its bearing whatever it does, which only the cone test (2) sees; the fill
    alone lets it step east."""
    result, reason = goal_reachable(NORTH_3, START, _bearing(degrees), LOW, HIGH, 2.0)
    assert result is reachable
    assert reachable or CONE_REASON in reason


def test_the_cone_edge_is_asin_of_the_speed_ratio() -> None:
    edge = np.degrees(np.arcsin(2.0 / 3.0))
    inside = _bearing(edge - 0.5) - START
    outside = _bearing(edge + 0.5) - START
    velocities = np.array([[3.0, 0.0, 0.0]])
    assert separating_direction(velocities, 2.0, inside) is None
    d = separating_direction(velocities, 2.0, outside)
    assert d is not None and d @ outside > 0.0 and 3.0 * d[0] + 2.0 < 0.0


def test_a_band_against_the_vehicle_across_the_lane_blocks_it() -> None:
    field = _band(-3.0, 0.0)
    bounds_high = np.array([400.0, 400.0, 40.0])
    reachable, reason = goal_reachable(field, BAND_START, BAND_GOAL, np.zeros(3),
                                       bounds_high, 2.0)
    assert not reachable and FLOOD_REASON in reason and "up to 3 m/s" in reason


def test_a_gap_in_the_band_lets_it_through_if_the_bounds_reach_the_gap() -> None:
    field = _band(-3.0, 0.0, gap=(300.0, 340.0))
    wide, narrow = np.array([400.0, 400.0, 40.0]), np.array([400.0, 280.0, 40.0])
    assert goal_reachable(field, BAND_START, BAND_GOAL, np.zeros(3), wide, 2.0) == (True, "")
    reachable, reason = goal_reachable(field, BAND_START, BAND_GOAL, np.zeros(3), narrow, 2.0)
    assert not reachable and FLOOD_REASON in reason


def test_a_cross_current_band_stronger_than_the_vehicle_can_be_ferried_across() -> None:
    """Flowing east at 3 m/s, the band sets the vehicle at least 1.12 m east per metre
    north; it crosses, drifting, and comes back west in still water.  (The check does
    not weigh that drift against the bounds: it is a necessary condition only.)"""
    field = _band(0.0, 3.0)
    bounds_high = np.array([400.0, 400.0, 40.0])
    assert goal_reachable(field, BAND_START, BAND_GOAL, np.zeros(3), bounds_high,
                          2.0) == (True, "")


def test_a_strong_surface_layer_can_be_dived_under_if_the_bounds_reach_deep_enough() -> None:
    field = DepthProfile((20.0, 25.0), ((-3.0, 0.0, 0.0), (-0.5, 0.0, 0.0)))
    start, goal = np.array([0.0, 0.0, 5.0]), np.array([200.0, 0.0, 5.0])
    deep, shallow = np.array([300.0, 300.0, 60.0]), np.array([300.0, 300.0, 15.0])
    low = np.array([-300.0, -300.0, 0.0])
    assert goal_reachable(field, start, goal, low, deep, 2.0) == (True, "")
    reachable, reason = goal_reachable(field, start, goal, low, shallow, 2.0)
    assert not reachable and FLOOD_REASON in reason


@pytest.mark.parametrize(("against", "reachable"), [(1.95, True), (2.05, False)])
def test_a_head_current_just_weaker_than_the_vehicle_can_be_stemmed(against: float,
                                                                    reachable: bool) -> None:
    """Upstream at 0.05 m/s over ground, or not at all (the fill would zigzag north-east
    and north-west; the cone test refutes it); a fast layer below the bounds keeps the
    fast path out of it."""
    field = DepthProfile((50.0, 100.0), ((-against, 0.0, 0.0), (0.0, 3.0, 0.0)))
    result, reason = goal_reachable(field, START, _bearing(0.0), LOW, np.array([300, 300, 40.0]),
                                    2.0)
    assert result is reachable
    assert reachable or reason.startswith("the goal is unreachable")


def test_a_current_turning_with_depth_widens_the_cone_to_their_hull() -> None:
    """North 3 m/s at the surface, east 3 m/s at 60 m: north-east is reachable by
    mixing the layers, west (which the fill allows) is not."""
    field = DepthProfile((0.0, 60.0), ((3.0, 0.0, 0.0), (0.0, 3.0, 0.0)))
    assert goal_reachable(field, START, _bearing(45.0, 200.0), LOW, HIGH, 2.0) == (True, "")
    reachable, reason = goal_reachable(field, START, _bearing(-90.0), LOW, HIGH, 2.0)
    assert not reachable and CONE_REASON in reason


class _Unsampled(CurrentField):
    """A weak field that fails if it is ever sampled."""

    kind = "test"

    def symbolic(self, position: Expr) -> Expr:
        raise AssertionError("sampled")

    def _at(self, positions: np.ndarray) -> np.ndarray:
        raise AssertionError("sampled")

    @property
    def max_speed(self) -> float:
        return 1.9


def test_a_current_weaker_than_the_vehicle_is_passed_without_a_fill() -> None:
    assert goal_reachable(_Unsampled(), START, _bearing(180.0), LOW, HIGH, 2.0) == (True, "")
    with pytest.raises(ValueError, match="speed > 0"):
        goal_reachable(_Unsampled(), START, START, LOW, HIGH, 0.0)


def test_forty_cells_a_side_take_well_under_half_a_second() -> None:
    rng = np.random.default_rng(0)
    shape = (30, 30, 10)
    values = np.zeros((*shape, 3))
    values[..., 0] = rng.uniform(3.0, 3.5, shape)        # strong everywhere: both tests run
    values[..., 1] = rng.uniform(-0.5, 0.5, shape)
    field = GriddedCurrent((-300.0, -300.0, 0.0), (600 / 29, 600 / 29, 60 / 9), shape, values)
    durations = []
    for degrees in (0.0, 30.0, 90.0):
        begun = time.perf_counter()
        goal_reachable(field, START, _bearing(degrees), LOW, HIGH, 2.0, cells=40)
        durations.append(time.perf_counter() - begun)
    assert min(durations) < 0.5, durations


class _CellField(CurrentField):
    """A current constant over each cell of the check's grid (the cell model), so the
    check's guarantee holds exactly."""

    kind = "test"

    def __init__(self, values: np.ndarray, low: np.ndarray, high: np.ndarray) -> None:
        self.values, self.low = values, low
        self.size = (high - low) / np.array(values.shape[:3])

    def symbolic(self, position: Expr) -> Expr:
        raise NotImplementedError("a numpy-only test field: the reachability check calls at()")

    def _at(self, positions: np.ndarray) -> np.ndarray:
        cell = np.floor((positions - self.low) / self.size).astype(int)
        cell = np.clip(cell, 0, np.array(self.values.shape[:3]) - 1)
        return np.asarray(self.values[cell[:, 0], cell[:, 1], cell[:, 2]])

    @property
    def max_speed(self) -> float:
        return float(np.max(np.linalg.norm(self.values, axis=-1)))


@pytest.mark.parametrize("seed", range(12))
def test_the_end_of_a_flown_trajectory_is_never_refuted(seed: int) -> None:
    """Fly Euler steps of ground velocity ``v_c(cell) + w``, ``|w| = 2`` m/s, inside the
    bounds, through a random cell-wise current; the end must be reachable.  Even seeds:
    a current of either sign, a wandering heading, 2000 steps (the fill decides).  Odd
    seeds: 3.16
    m/s, +-0.05, everywhere (the cone test runs) and a heading 120-135 deg off it for
    400 steps, ending within 2 deg of the edge of the downstream cone."""
    rng = np.random.default_rng(seed)
    low, high, cells, speed, dt = np.zeros(3), np.array([100.0, 100.0, 20.0]), 10, 2.0, 0.05
    values = rng.normal(scale=1.5, size=(cells, cells, cells, 3))
    heading, wander, steps = rng.normal(size=3), 0.3, 2000
    position = np.array([50.0, 50.0, 10.0])
    if seed % 2:
        values = 0.03 * values + np.array([3.0, 1.0, 0.0])
        off = np.radians(rng.uniform(120.0, 135.0)) * rng.choice([-1.0, 1.0])
        along = np.arctan2(1.0, 3.0) + off
        heading, wander, steps = np.array([np.cos(along), np.sin(along), 0.0]), 0.01, 400
        position = np.array([10.0, 50.0, 10.0])
    field = _CellField(values, low, high)
    start = position.copy()
    for _ in range(steps):
        heading += rng.normal(scale=wander, size=3)
        w = speed * heading / np.linalg.norm(heading)
        step = position + dt * (field.at(position) + w)
        if np.all((step >= low) & (step < high)):
            position = step
        else:
            heading = rng.normal(size=3)
    assert np.linalg.norm(position - start) > 1.0
    reachable, reason = goal_reachable(field, start, position, low, high, speed, cells=cells)
    assert reachable, reason
