"""Exact first and second derivatives of the NPO's NLP, interval by interval, compiled.

CasADi's automatic Hessian of the mapped multiple-shooting intervals runs on
its virtual machine over some twenty directional sweeps: 0.28 s per
evaluation at 320 intervals, 60 % of a maze-like solve, and the Jacobian
another 25 %.  Here both are assembled from four small functions of one
interval's pieces, generated as C and compiled once per vehicle, current and
sub-step count (:mod:`rksp.dynamics.compiled`, ``-O1``), whatever the
interval count:

- ``step``: one RK4 sub-step ``z' = phi(z, r, h)`` (``h = T / N``) and its
  Jacobian in ``y = (z, r, h)``;
- ``step_hessian``: ``d2(mu . phi) / dy2``;
- ``sample``: the rows checked at a node or sub-step (pitch rate, yaw rate,
  pitch, the speed band's two rows) and their Jacobian in ``(z, h)``;
- ``sample_hessian``: the gradient and Hessian in ``(z, h)`` of those rows
  weighted by their multipliers plus the node's objective terms.

The Lagrangian is a sum of interval terms.  Interval ``k`` in its own
coordinates ``y``, with sub-steps ``z_0 = z_k .. z_m``::

    forward   z_{j+1} = phi(z_j, r, h),  P_j = d(z_j, r, h)/dy,  P_{j+1} = [Jphi_j P_j; 0 I]
    backward  mu_m = -lam_gap,  mu_j = Jphi_j[:, z]^T mu_{j+1} + grad_z l_j
    Hessian   H_k = sum_j P_j^T d2(mu_{j+1} . phi)(y_j) P_j + sum_j Q_j^T d2 l_j Q_j + rate penalty

(``l_j``: the sample Lagrangian at ``z_j``, the node at ``j = 0``; ``Q_j =
d(z_j, h)/dy``), which is the chain rule of second order.  The rows that are
linear (start, clearance, the gaps' ``z_{k+1}``) and the goal's ball are added
as they are.  The blocks are summed into the NLP's sparsity with a constant
sparse matrix; ``h = T / N`` scales the final-time entries.  The tests compare
both against CasADi's own derivatives of the same NLP.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca

from rksp.dynamics.compiled import compile_function, is_cached
from rksp.dynamics.current import CurrentField
from rksp.dynamics.integrator import rk4
from rksp.dynamics.model import auv_ode, euler_rates, water_velocity
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.state import ELEVATOR, NU, NX, PHI, RUDDER, THETA, THRUST, Expr, Q, R
from rksp.planner.core.objective import SPEED_TRANSIENT_S

NZ = NX + NU            # NLP state: vehicle state and actuator positions
NY = NZ + NU + 1        # an interval's coordinates y = (z, r, h)
NS = NZ + 1             # a sample's coordinates (z, h)
SAMPLE_ROWS = ("pitch_rate", "yaw_rate", "pitch_between", "speed_above", "speed_below")
OPTIMISATION = "-O1"    # -O3 takes minutes on the step Hessian for a few % of speed
#: the pieces this process has compiled or loaded (their arguments)
_LOADED: set[tuple[object, ...]] = set()


@dataclass(frozen=True)
class PieceSet:
    """The functions of one interval's pieces (module docstring) and the fin-change
    penalty's Hessian in ``(r, h)``."""

    step: ca.Function
    step_hessian: ca.Function
    sample: ca.Function
    sample_hessian: ca.Function
    rate_penalty: ca.Function


@dataclass(frozen=True)
class IntervalPieces:
    """An interval's pieces compiled (``backend``: ``compiled-c``, or ``casadi-vm``
    without a C compiler) and their symbolic originals (SX: the blocks' sparsity)."""

    compiled: PieceSet
    symbolic: PieceSet
    backend: str


def _sample_rows(current: CurrentField, z: Expr, h: Expr, tau: Expr, terms: Expr) -> Expr:
    """The five sample rows of :data:`SAMPLE_ROWS` at state ``z``, sample time ``tau``
    (in intervals of ``h`` s); ``terms``: :meth:`OCPTerms.parameters`."""
    theta_rate, psi_rate = euler_rates(z[PHI], z[THETA], z[Q], z[R])
    u_water = water_velocity(z[:NX], current)[0]
    low, high, u0 = terms[0], terms[1], terms[2]
    t = tau * h / SPEED_TRANSIENT_S
    fade = (1.0 + t) * ca.exp(-t)
    speed_low = low - ca.fmax(0.0, low - u0) * fade
    speed_high = high + ca.fmax(0.0, u0 - high) * fade
    return ca.vertcat(theta_rate, psi_rate, z[THETA], u_water - speed_low,
                      speed_high - u_water)


def _sample_cost(p: VehicleParameters, current: CurrentField, z: Expr, h: Expr,
                 w_fin: Expr, w_energy: Expr, terms: Expr, w_fin_scale: float) -> Expr:
    """A node's objective terms (s): the fin-deflection penalty (weight ``w_fin``) and
    its share ``w_energy`` of the propulsive energy over the reference power."""
    fins = z[NX + RUDDER:NX + ELEVATOR + 1]
    u_water = water_velocity(z[:NX], current)[0]
    return (w_fin * w_fin_scale * ca.sumsqr(fins) / p.fin_max**2
            + w_energy * h * z[NX + THRUST] * u_water / terms[4])


@lru_cache(maxsize=8)
def symbolic_pieces(p: VehicleParameters, current: CurrentField, substeps: int,
                    w_fin: float, w_rate: float) -> PieceSet:
    """The symbolic (SX) pieces of a vehicle's interval (``w_fin``, ``w_rate``: the
    objective's fin-deflection and fin-change weights, s per fin_max^2)."""
    z, r, h, mu = (ca.SX.sym("z", NZ), ca.SX.sym("r", NU), ca.SX.sym("h"),
                   ca.SX.sym("mu", NZ))
    model = auv_ode(p, current)
    zr = ca.SX.sym("zr", NZ)
    ramped = ca.Function("ramped", [zr, r], [ca.vertcat(model(zr[:NX], zr[NX:]), r)])
    y = ca.vertcat(z, r, h)
    after = rk4(ramped, z, r, h / substeps)
    step = ca.Function("ocp_step", [z, r, h], [after, ca.jacobian(after, y)])
    step_hessian = ca.Function("ocp_step_hessian", [z, r, h, mu],
                               [ca.hessian(ca.dot(mu, after), y)[0]])
    tau, terms, lam = ca.SX.sym("tau"), ca.SX.sym("terms", 5), ca.SX.sym("lam", 5)
    lam_f, wf, we = ca.SX.sym("lam_f"), ca.SX.sym("w_fin"), ca.SX.sym("w_energy")
    s = ca.vertcat(z, h)
    rows = _sample_rows(current, z, h, tau, terms)
    sample = ca.Function("ocp_sample", [z, h, tau, terms], [rows, ca.jacobian(rows, s)])
    lagrangian = (ca.dot(lam, rows)
                  + lam_f * _sample_cost(p, current, z, h, wf, we, terms, w_fin))
    hess, grad = ca.hessian(lagrangian, s)
    sample_hessian = ca.Function("ocp_sample_hessian",
                                 [z, h, tau, terms, lam, lam_f, wf, we],
                                 [grad, hess])
    change = h * r[RUDDER:ELEVATOR + 1]
    rate_penalty = ca.Function("ocp_rate_penalty", [r, h, lam_f], [ca.hessian(
        lam_f * w_rate * ca.sumsqr(change) / p.fin_max**2, ca.vertcat(r, h))[0]])
    return PieceSet(step, step_hessian, sample, sample_hessian, rate_penalty)


def _compiled(pieces: PieceSet) -> tuple[ca.Function, ...]:
    return pieces.step, pieces.step_hessian, pieces.sample, pieces.sample_hessian


@lru_cache(maxsize=8)
def interval_pieces(p: VehicleParameters, current: CurrentField, substeps: int,
                    w_fin: float, w_rate: float) -> IntervalPieces:
    """The pieces of :func:`symbolic_pieces` compiled (about 13 s on a 2-core Xeon the
    first time on a machine, then loaded from the cache in well under a second)."""
    symbolic = symbolic_pieces(p, current, substeps, w_fin, w_rate)
    _LOADED.add((p, current, substeps, w_fin, w_rate))
    (step, b1), (hessian, b2), (sample, b3), (sample_hessian, b4) = (
        compile_function(f, OPTIMISATION) for f in _compiled(symbolic))
    return IntervalPieces(PieceSet(step, hessian, sample, sample_hessian, symbolic.rate_penalty),
                          symbolic, "/".join(sorted({b1, b2, b3, b4})))


def pieces_compiled(p: VehicleParameters, current: CurrentField, substeps: int,
                    w_fin: float, w_rate: float) -> bool:
    """Whether :func:`interval_pieces` of these arguments only loads (or has already
    loaded) its compiled code, rather than compiling it."""
    if (p, current, substeps, w_fin, w_rate) in _LOADED:
        return True
    symbolic = symbolic_pieces(p, current, substeps, w_fin, w_rate)
    return all(is_cached(f, OPTIMISATION) for f in _compiled(symbolic))


def interval_jacobian(pieces: IntervalPieces, substeps: int, symbolic: bool = False
                      ) -> ca.Function:
    """``(z, r, h, tau, terms) -> (dz_m/dy (NZ x NY), node rows' d/d(z, h) (5 x NS),
    sub-step rows' d/dy (5 (m-1) x NY))`` of one interval (``tau``: its index); MX over
    the compiled pieces, or SX over the symbolic ones (``symbolic``, for sparsity)."""
    use = pieces.symbolic if symbolic else pieces.compiled
    step, sample = use.step, use.sample
    sym = ca.SX.sym if symbolic else ca.MX.sym
    z, r, h, tau, terms = sym("z", NZ), sym("r", NU), sym("h"), sym("tau"), sym("terms", 5)
    e = ca.DM.eye(NY)[NZ:, :]               # d(r, h)/dy
    P, zj, inner = ca.DM.eye(NY), z, []
    _, node = sample(z, h, tau, terms)
    for j in range(1, substeps + 1):
        zj, jac = step(zj, r, h)
        Sz = ca.mtimes(jac, P)
        P = ca.vertcat(Sz, e)
        if j < substeps:
            _, rows = sample(zj, h, tau + j / substeps, terms)
            inner.append(ca.mtimes(rows, ca.vertcat(Sz, e[-1:, :])))
    outputs = [Sz, node, ca.vertcat(*inner)]
    return ca.Function("interval_jacobian", [z, r, h, tau, terms],
                       outputs if symbolic else [ca.densify(o) for o in outputs])


def interval_hessian(pieces: IntervalPieces, substeps: int, symbolic: bool = False
                     ) -> ca.Function:
    """``(z, r, h, tau, lam_gap, lam_node, lam_inner, lam_f, w_energy, terms) -> H``
    (NY x NY): the Hessian in ``y`` of one interval's part of the Lagrangian (module
    docstring; ``lam_inner``: 5 x (m-1), ``w_energy``: the node's energy weight)."""
    use = pieces.symbolic if symbolic else pieces.compiled
    step, step_hessian, sample_hessian = use.step, use.step_hessian, use.sample_hessian
    sym = ca.SX.sym if symbolic else ca.MX.sym
    m = substeps
    z, r, h, tau = sym("z", NZ), sym("r", NU), sym("h"), sym("tau")
    lam_gap, lam_node, lam_inner = sym("lam_gap", NZ), sym("lam_node", 5), sym("lam_in", 5, m - 1)
    lam_f, w_energy, terms = sym("lam_f"), sym("w_energy"), sym("terms", 5)
    e = ca.DM.eye(NY)[NZ:, :]
    zs, jacs, Ps = [z], [], [ca.DM.eye(NY)]
    for j in range(m):
        after, jac = step(zs[j], r, h)
        zs.append(after)
        jacs.append(jac)
        Ps.append(ca.vertcat(ca.mtimes(jac, Ps[j]), e))
    samples = [sample_hessian(z, h, tau, terms, lam_node, lam_f, 1.0, w_energy)]
    samples += [sample_hessian(zs[j], h, tau + j / m, terms, lam_inner[:, j - 1], lam_f,
                               0.0, 0.0) for j in range(1, m)]
    H = ca.diagcat(ca.DM(NZ, NZ), use.rate_penalty(r, h, lam_f))
    mu = -lam_gap
    for j in reversed(range(m)):
        H += ca.mtimes([Ps[j].T, step_hessian(zs[j], r, h, mu), Ps[j]])
        if j > 0:
            mu = ca.mtimes(jacs[j][:, :NZ].T, mu) + samples[j][0][:NZ]
    for j in range(m):
        Qj = ca.vertcat(Ps[j][:NZ, :], e[-1:, :])
        H += ca.mtimes([Qj.T, samples[j][1], Qj])
    return ca.Function("interval_hessian", [z, r, h, tau, lam_gap, lam_node, lam_inner,
                                            lam_f, w_energy, terms],
                       [H if symbolic else ca.densify(H)])
