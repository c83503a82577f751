"""Current fields: numpy and CasADi forms agree, the grid against an independent
trilinear, compiled C, derivatives, hashing, and the velocity through the water."""

from __future__ import annotations

import functools
import itertools
import pickle

import casadi as ca
import numpy as np
import pytest

from rksp.dynamics.compiled import compile_native
from rksp.dynamics.current import (
    STILL_WATER,
    CurrentField,
    DepthProfile,
    GriddedCurrent,
    UniformCurrent,
    body_to_ned,
    relative_velocity,
)
from rksp.dynamics.model import J1

RNG = np.random.default_rng(7)
PROFILE = DepthProfile((5.0, 20.0, 60.0),
                       ((1.0, 0.0, 0.0), (0.0, 2.0, 0.1), (-0.5, -0.5, 0.0)))


def _grid(shape: tuple[int, int, int] = (4, 5, 3), seed: int = 0) -> GriddedCurrent:
    values = np.random.default_rng(seed).normal(size=(*shape, 3))
    return GriddedCurrent((-10.0, 5.0, 0.0), (7.0, 3.0, 12.5), shape, values)


def _trilinear(field: GriddedCurrent, point: np.ndarray) -> np.ndarray:
    """An independent trilinear interpolation of one point: per axis the bracketing
    nodes by searchsorted, the eight weights as products, the point clamped first."""
    axes = [field.origin[i] + field.spacing[i] * np.arange(field.shape[i]) for i in range(3)]
    brackets = []
    for axis, x in zip(axes, point, strict=True):
        x = min(max(x, axis[0]), axis[-1])
        upper = min(max(int(np.searchsorted(axis, x, side="right")), 1), len(axis) - 1)
        share = (x - axis[upper - 1]) / (axis[upper] - axis[upper - 1])
        brackets.append(((upper - 1, 1.0 - share), (upper, share)))
    total = np.zeros(3)
    for (i, wi), (j, wj), (k, wk) in itertools.product(*brackets):
        total += wi * wj * wk * field.values[i, j, k]
    return total


def _symbolic_at(field: CurrentField, points: np.ndarray) -> np.ndarray:
    p = ca.SX.sym("p", 3)
    f = ca.Function("f", [p], [field.symbolic(p)])
    return np.array([np.asarray(f(x)).ravel() for x in points])


def _points(n: int, low: np.ndarray, high: np.ndarray, spill: float = 0.3) -> np.ndarray:
    """Random points over the box [low, high] widened by ``spill`` of its size."""
    span = high - low
    return RNG.uniform(low - spill * span, high + spill * span, size=(n, 3))


def test_still_water_is_zero_everywhere_and_combines_with_sx() -> None:
    p = ca.SX.sym("p", 3)
    assert STILL_WATER.kind == "still" and STILL_WATER.is_still
    assert STILL_WATER.max_speed == 0.0
    assert np.array_equal(STILL_WATER.at(np.ones((4, 3))), np.zeros((4, 3)))
    assert np.array_equal(STILL_WATER.at(np.ones(3)), np.zeros(3))
    moved = ca.Function("f", [p], [p + STILL_WATER.symbolic(p)])
    assert np.allclose(np.asarray(moved([1, 2, 3])).ravel(), [1, 2, 3])
    assert hash(STILL_WATER) == hash(type(STILL_WATER)())


def test_uniform_current_everywhere_the_same() -> None:
    field = UniformCurrent((0.3, -0.4, 0.0))
    assert field.kind == "uniform" and not field.is_still
    assert field.max_speed == pytest.approx(0.5)
    points = _points(6, np.zeros(3), np.full(3, 100.0))
    assert np.allclose(field.at(points), [0.3, -0.4, 0.0])
    assert np.allclose(_symbolic_at(field, points), [0.3, -0.4, 0.0])
    assert UniformCurrent((0, 0, 0)).is_still
    with pytest.raises(ValueError, match="3 finite numbers"):
        UniformCurrent((1.0, np.nan, 0.0))


def test_depth_profile_is_linear_between_knots_and_held_outside() -> None:
    assert np.allclose(PROFILE.at(np.array([0.0, 0.0, 20.0])), [0.0, 2.0, 0.1])
    assert np.allclose(PROFILE.at(np.array([9.0, 9.0, 12.5])), [0.5, 1.0, 0.05])
    assert np.allclose(PROFILE.at(np.array([[0, 0, -50.0], [0, 0, 1.0]])), [1.0, 0.0, 0.0])
    assert np.allclose(PROFILE.at(np.array([0, 0, 900.0])), [-0.5, -0.5, 0.0])
    assert PROFILE.max_speed == pytest.approx(np.hypot(2.0, 0.1))


def test_depth_profile_interpolates_components_so_the_direction_turns_the_short_way() -> None:
    north_west, north_east = np.radians(350.0), np.radians(10.0)
    field = DepthProfile((0.0, 10.0), ((np.cos(north_west), np.sin(north_west), 0.0),
                                       (np.cos(north_east), np.sin(north_east), 0.0)))
    middle = field.at(np.array([0.0, 0.0, 5.0]))
    assert middle[0] == pytest.approx(np.cos(np.radians(10.0)))
    assert middle[1] == pytest.approx(0.0, abs=1e-12)


def test_depth_profile_symbolic_agrees_compiles_and_validates() -> None:
    points = _points(40, np.array([0, 0, 5.0]), np.array([10, 10, 60.0]))
    assert np.allclose(_symbolic_at(PROFILE, points), PROFILE.at(points), atol=1e-12)
    p = ca.SX.sym("p", 3)
    native = compile_native(ca.Function("profile_test", [p], [PROFILE.symbolic(p)]))
    if native is not None:
        assert np.allclose(native(points[0])[0].ravel(), PROFILE.at(points[0]))
    single = DepthProfile((3.0,), ((0.1, 0.2, 0.0),))
    assert np.allclose(_symbolic_at(single, points[:3]), [0.1, 0.2, 0.0])
    with pytest.raises(ValueError, match="strictly increasing"):
        DepthProfile((0.0, 0.0), ((0, 0, 0), (1, 0, 0)))
    with pytest.raises(ValueError, match="one velocity per depth"):
        DepthProfile((0.0, 1.0), ((0, 0, 0),))


def test_grid_matches_an_independent_trilinear_inside_and_clamps_outside() -> None:
    field = _grid()
    low = np.array(field.origin)
    high = low + (np.array(field.shape) - 1) * np.array(field.spacing)
    points = _points(200, low, high)
    expected = np.array([_trilinear(field, x) for x in points])
    assert np.allclose(field.at(points), expected, atol=1e-12)
    node = low + np.array([2, 3, 1]) * np.array(field.spacing)
    assert np.allclose(field.at(node), field.values[2, 3, 1])
    outside = high + np.array([50.0, 0.0, 100.0])
    assert np.allclose(field.at(outside), field.values[-1, -1, -1])
    assert field.max_speed == pytest.approx(np.max(np.linalg.norm(field.values, axis=-1)))


def test_grid_symbolic_compiles_to_c_and_agrees_with_numpy() -> None:
    field = _grid((6, 4, 5), seed=3)
    low = np.array(field.origin)
    high = low + (np.array(field.shape) - 1) * np.array(field.spacing)
    points = _points(100, low, high)
    p = ca.SX.sym("p", 3)
    native = compile_native(ca.Function("grid_current_test", [p], [field.symbolic(p)]))
    assert native is not None, "no C compiler: the grid's code generation is untested"
    compiled = np.array([native(x)[0].ravel() for x in points])
    assert np.allclose(compiled, field.at(points), atol=1e-12)
    assert np.allclose(_symbolic_at(field, points), field.at(points), atol=1e-12)


def test_grid_symbolic_is_differentiable_with_the_trilinear_slope() -> None:
    field = _grid((5, 5, 5), seed=4)
    p = ca.SX.sym("p", 3)
    v = field.symbolic(p)
    jacobian = ca.Function("j", [p], [ca.jacobian(v, p)])
    low = np.array(field.origin)
    high = low + (np.array(field.shape) - 1) * np.array(field.spacing)
    for x in _points(30, low, high, spill=0.2):
        value = np.asarray(jacobian(x))
        assert np.all(np.isfinite(value))
        inside = np.all((x > low) & (x < high))
        if inside:
            h = 1e-6
            numeric = np.column_stack([(field.at(x + h * e) - field.at(x - h * e)) / (2 * h)
                                       for e in np.eye(3)])
            assert np.allclose(value, numeric, atol=1e-5)
    mx = ca.MX.sym("p", 3)
    assert ca.Function("m", [mx], [field.symbolic(mx)]).n_out() == 1


def test_grid_hash_and_equality_follow_the_content() -> None:
    a, b, other = _grid(seed=1), _grid(seed=1), _grid(seed=2)
    assert a == b and hash(a) == hash(b) and a.digest == b.digest
    assert a != other and a.digest != other.digest
    assert a != UniformCurrent((0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="read-only"):
        a.values[0, 0, 0, 0] = 1.0
    calls: list[str] = []

    @functools.lru_cache(maxsize=4)
    def keyed(field: CurrentField) -> str:
        calls.append(field.kind)
        return field.kind

    keyed(a)
    keyed(b)
    assert calls == ["grid"]
    copy = pickle.loads(pickle.dumps(a))
    assert copy == a and not copy.values.flags.writeable


def test_grid_rejects_bad_geometry() -> None:
    with pytest.raises(ValueError, match="at least 2"):
        GriddedCurrent((0, 0, 0), (1, 1, 1), (1, 2, 2), np.zeros((1, 2, 2, 3)))
    with pytest.raises(ValueError, match="positive"):
        GriddedCurrent((0, 0, 0), (1, 0, 1), (2, 2, 2), np.zeros((2, 2, 2, 3)))
    with pytest.raises(ValueError, match="finite"):
        GriddedCurrent((0, 0, 0), (1, 1, 1), (2, 2, 2), np.full((2, 2, 2, 3), np.inf))


def test_at_rejects_wrong_shapes() -> None:
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        PROFILE.at(np.zeros((4, 2)))


def test_body_to_ned_is_the_model_j1() -> None:
    attitudes = RNG.uniform(-1.5, 1.5, size=(10, 3))
    ours = body_to_ned(attitudes)
    for attitude, rotation in zip(attitudes, ours, strict=True):
        assert np.allclose(rotation, np.asarray(ca.DM(J1(*attitude))), atol=1e-12)


def test_relative_velocity_subtracts_the_current_in_body_axes() -> None:
    state = np.zeros(12)
    state[5] = np.pi / 2                         # heading east
    state[6] = 1.5                               # surge 1.5 m/s
    east = UniformCurrent((0.0, 1.0, 0.0))
    assert np.allclose(relative_velocity(state, east), [0.5, 0.0, 0.0])
    assert np.allclose(relative_velocity(state, STILL_WATER), [1.5, 0.0, 0.0])
    states = np.zeros((8, 12))
    states[:, :3] = _points(8, np.zeros(3), np.full(3, 50.0))
    states[:, 3:6] = RNG.uniform(-0.5, 0.5, size=(8, 3))
    states[:, 6:9] = RNG.normal(size=(8, 3))
    water = PROFILE.at(states[:, :3])
    expected = [s[6:9] - np.asarray(ca.DM(J1(*s[3:6]))).T @ w
                for s, w in zip(states, water, strict=True)]
    assert np.allclose(relative_velocity(states, PROFILE), expected, atol=1e-12)
    with pytest.raises(ValueError, match="states"):
        relative_velocity(np.zeros((3, 9)), PROFILE)
