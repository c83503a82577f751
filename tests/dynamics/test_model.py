"""The CasADi model against an independent numpy evaluation of eqs. (3)-(11)."""

from __future__ import annotations

import casadi as ca
import numpy as np

from rksp.dynamics import reference_numpy as ref
from rksp.dynamics.model import J1, J2, auv_ode, euler_rates, mass_matrix
from rksp.dynamics.parameters import VehicleParameters


def _random_inputs(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    x = np.concatenate([
        rng.uniform(-500, 500, 3),
        rng.uniform(-0.6, 0.6, 1), rng.uniform(-0.7, 0.7, 1), rng.uniform(-np.pi, np.pi, 1),
        rng.uniform(-0.5, 2.5, 1), rng.uniform(-0.5, 0.5, 2),
        rng.uniform(-0.3, 0.3, 3),
    ])
    controls = np.array([rng.uniform(-0.26, 0.26), rng.uniform(-0.26, 0.26), rng.uniform(0, 20)])
    return x, controls


def test_casadi_model_matches_numpy_reference_at_1000_random_points() -> None:
    p = VehicleParameters.default()
    f = auv_ode(p)
    rng = np.random.default_rng(20261212)
    worst = 0.0
    for _ in range(1000):
        x, controls = _random_inputs(rng)
        expected = ref.state_derivative(x, controls, p)
        got = np.asarray(f(x, controls)).ravel()
        worst = max(worst, float(np.max(np.abs(got - expected)) / np.max(np.abs(expected))))
    assert worst < 1e-9


def test_model_matches_reference_with_off_centre_gravity_and_buoyancy() -> None:
    # the default vehicle has xg = yg = 0 and B = W; exercise those terms too
    p = VehicleParameters.default().with_overrides(
        {"xg": 0.03, "yg": -0.01, "xb": 0.02, "zb": -0.005, "net_buoyancy": 4.0})
    f = auv_ode(p)
    rng = np.random.default_rng(7)
    for _ in range(200):
        x, controls = _random_inputs(rng)
        expected = ref.state_derivative(x, controls, p)
        got = np.asarray(f(x, controls)).ravel()
        assert np.max(np.abs(got - expected)) / np.max(np.abs(expected)) < 1e-9


def test_mass_matrix_is_invertible_and_added_mass_increases_inertia() -> None:
    p = VehicleParameters.default()
    m = mass_matrix(p)
    assert np.linalg.cond(m) < 1e3
    assert np.all(np.diag(m) >= np.array([p.m, p.m, p.m, p.Ixx, p.Iyy, p.Izz]))


def test_J1_is_a_rotation() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        phi, theta, psi = rng.uniform(-1, 1, 3)
        r = np.array(J1(phi, theta, psi))
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-12)
        assert np.isclose(np.linalg.det(r), 1.0)


def test_yaw_zero_points_north_and_positive_yaw_turns_east() -> None:
    p = VehicleParameters.default()
    f = auv_ode(p)
    x = np.zeros(12)
    x[6] = 1.0
    assert np.allclose(np.asarray(f(x, [0, 0, 0])).ravel()[:3], [1, 0, 0], atol=1e-12)
    x[5] = np.pi / 2
    assert np.allclose(np.asarray(f(x, [0, 0, 0])).ravel()[:3], [0, 1, 0], atol=1e-12)


def test_euler_rates_are_rows_of_J2_in_numpy_and_casadi_alike() -> None:
    rng = np.random.default_rng(5)
    phi, theta, q, r = (rng.uniform(-0.6, 0.6, 50) for _ in range(4))
    theta_rate, psi_rate = euler_rates(phi, theta, q, r)
    for k in range(50):
        j2 = np.array(J2(phi[k], theta[k]))
        expected = j2 @ np.array([0.0, q[k], r[k]])
        assert np.allclose([theta_rate[k], psi_rate[k]], expected[1:], rtol=1e-12, atol=1e-15)
    symbols = [ca.SX.sym(name) for name in ("phi", "theta", "q", "r")]
    rates = ca.Function("rates", symbols, list(euler_rates(*symbols)))
    symbolic = np.array([[float(v) for v in rates(*args)]
                         for args in zip(phi, theta, q, r, strict=True)])
    assert np.allclose(symbolic, np.column_stack([theta_rate, psi_rate]), rtol=1e-13, atol=1e-16)
