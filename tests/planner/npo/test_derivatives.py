"""The compiled interval derivatives against CasADi's automatic ones, on the same NLP.

For each kind of OCP (time with a speed band, energy, no band, a current that
varies with depth), the constraint Jacobian and the upper triangle of the
Lagrangian's Hessian that IPOPT is given must equal CasADi's own derivatives
of the NLP's ``f`` and ``g`` at a random point with random multipliers, and
have the same sparsity up to a few explicit zeros.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from rksp.dynamics.current import DepthProfile, UniformCurrent
from rksp.dynamics.parameters import VehicleParameters
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.problem import Goal
from rksp.planner.npo.corridor import HalfSpaces
from rksp.planner.npo.nlp_derivatives import Placement
from rksp.planner.npo.ocp import MultipleShootingOCP, OCPShape

P = VehicleParameters.default()
CASES = {
    "time, speed band": OCPShape(P, 10, 8, 4),
    "energy": OCPShape(P, 12, 8, 4, energy=True),
    "no band, 3 sub-steps": OCPShape(P, 10, 4, 3, speed_band=False),
    "uniform current": OCPShape(P, 10, 8, 4, current=UniformCurrent((0.3, -0.2, 0.0))),
    "depth profile": OCPShape(P, 10, 8, 4, energy=True, current=DepthProfile(
        (0.0, 40.0), ((0.4, 0.0, 0.0), (0.0, 0.3, 0.0)))),
}


def _point(ocp: MultipleShootingOCP, seed: int) -> tuple[np.ndarray, ...]:
    """A random state near cruise (T 50-60 s), random parameters and multipliers."""
    rng = np.random.default_rng(seed)
    n_w, n_p = ocp.solver.size_in(0)[0], ocp.solver.size_in(1)[0]
    w = rng.normal(size=n_w) * 0.02
    w[6:15 * (ocp.shape.nodes + 1):15] += 1.5      # surge
    w[2:15 * (ocp.shape.nodes + 1):15] += 30.0     # depth
    w[-1] = 50.0 + 10.0 * rng.random()
    p = rng.normal(size=n_p)
    p[-5:] = [1.2, 1.8, 1.5, 30.0, 60.0]
    return w, p, np.array([1.3]), rng.normal(size=len(ocp.lbg))


def _dense(value: ca.DM) -> np.ndarray:
    return np.array(ca.densify(value))


@pytest.mark.parametrize("name", CASES)
def test_compiled_derivatives_equal_casadis(name: str) -> None:
    shape = CASES[name]
    compiled = MultipleShootingOCP(shape)
    automatic = MultipleShootingOCP(dataclasses.replace(shape, compiled_derivatives=False))
    assert compiled.derivatives == "compiled-c" and automatic.derivatives == "casadi"
    w, p, lam_f, lam_g = _point(compiled, seed=len(name))
    g_c, jac_c = compiled.solver.get_function("nlp_jac_g")(w, p)
    g_a, jac_a = automatic.solver.get_function("nlp_jac_g")(w, p)
    np.testing.assert_allclose(_dense(g_c), _dense(g_a), rtol=0, atol=1e-12)
    scale = np.abs(_dense(jac_a)).max()
    np.testing.assert_allclose(_dense(jac_c), _dense(jac_a), rtol=0, atol=1e-12 * scale)
    hess_c = _dense(compiled.solver.get_function("nlp_hess_l")(w, p, lam_f, lam_g))
    hess_a = _dense(automatic.solver.get_function("nlp_hess_l")(w, p, lam_f, lam_g))
    assert np.allclose(hess_c, np.triu(hess_c))
    scale = np.abs(hess_a).max()
    np.testing.assert_allclose(hess_c, np.triu(hess_a), rtol=0, atol=1e-12 * scale)
    # the same structure, give or take explicit zeros
    for fn in ("nlp_jac_g", "nlp_hess_l"):
        ours = compiled.solver.get_function(fn)
        theirs = automatic.solver.get_function(fn)
        extra = ours.sparsity_out(ours.n_out() - 1).nnz() - theirs.sparsity_out(
            theirs.n_out() - 1).nnz()
        assert 0 <= extra <= 0.01 * theirs.sparsity_out(theirs.n_out() - 1).nnz()


def test_compiled_solve_matches_automatic() -> None:
    """IPOPT reaches the same optimum with either set of derivatives: a turn and a climb
    past one half-space."""
    from tests.planner.npo.test_ocp import OPEN, START, U_TRIM, straight

    warm = straight(np.array([120.0, 40.0, 22.0]), 12)
    goal = Goal(np.array([120.0, 40.0, 22.0]), 5.0)
    half_spaces = HalfSpaces.open_water(12, 1)
    normals = half_spaces.normals.copy()
    normals[:, 0] = [0.0, -1.0, 0.0]
    offsets = np.full_like(half_spaces.offsets, -45.0)
    half_spaces = HalfSpaces(normals, offsets, half_spaces.drifts)
    solutions = []
    for compiled in (True, False):
        ocp = MultipleShootingOCP(OCPShape(P, 12, 1, 4, compiled_derivatives=compiled))
        solutions.append(ocp.solve(START, U_TRIM, goal, OPEN, half_spaces, warm,
                                   Deadline.never(), 60.0))
    ours, theirs = solutions
    assert ours.converged and theirs.converged, (ours.ipopt_return, theirs.ipopt_return)
    assert abs(ours.T - theirs.T) <= 1e-6 * theirs.T
    np.testing.assert_allclose(ours.states, theirs.states, atol=1e-4)


def test_placement_sums_what_meets() -> None:
    """Entries placed at one (row, column) add up, scaled; the matrix has their sparsity."""
    place = Placement((3, 3))
    place.add(np.array([0, 2, 2]), np.array([0, 1, 1]), np.array([0, 1, 2]),
              np.array([1.0, 2.0, 0.5]))
    x = ca.MX.sym("x", 3)
    matrix = ca.Function("m", [x], [place.matrix(x)])([1.0, 10.0, 100.0])
    assert matrix.nnz() == 2
    np.testing.assert_array_equal(_dense(matrix), [[1, 0, 0], [0, 0, 0], [0, 70, 0]])
