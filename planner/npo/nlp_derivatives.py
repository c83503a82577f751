"""The NLP's Jacobian of the constraints and Hessian of the Lagrangian, assembled.

The interval blocks of :mod:`rksp.planner.npo.derivatives` (mapped over the
N intervals on two threads), the last node's sample rows, the linear rows
and the goal's ball are placed into the NLP's sparsity by one constant sparse
matrix (:class:`Placement`): each structural non-zero of a block (from the
blocks' symbolic originals) goes to its row and column, scaled by ``1 / N``
per final-time index (``h = T / N``), and the final time's entries of all
intervals are summed.  ``jac_g`` and ``hess_lag`` are then what IPOPT is
given instead of CasADi's automatic derivatives.

The layout of ``w`` is :class:`~rksp.planner.npo.ocp.MultipleShootingOCP`'s:
node ``k``'s ``z`` at ``NZ k``, interval ``k``'s rates at ``NZ (N+1) + NU k``,
``T`` last; the parameters' is its ``params``; the rows are its table's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from rksp.dynamics.state import NU, NX
from rksp.planner.npo.derivatives import (
    NS,
    NY,
    NZ,
    SAMPLE_ROWS,
    IntervalPieces,
    interval_hessian,
    interval_jacobian,
)

LAM_NODE, LAM_INNER = NZ, NZ + 5   # where an interval's multipliers start (after the gap's)


@dataclass(frozen=True)
class Layout:
    """Where things are in ``w``, ``p`` and ``g`` for ``nodes`` N intervals of
    ``substeps`` m RK4 steps, ``slots`` half-spaces per node; ``rows``: the table's
    row slices by name."""

    nodes: int
    substeps: int
    slots: int
    rows: dict[str, slice]
    n_g: int

    @property
    def n_w(self) -> int:
        """Decision variables."""
        return NZ * (self.nodes + 1) + NU * self.nodes + 1

    def y_columns(self, k: np.ndarray) -> np.ndarray:
        """(len(k), NY): the ``w`` index of each of interval ``k``'s coordinates (z, r, h->T)."""
        k = np.asarray(k)[:, None]
        z = NZ * k + np.arange(NZ)
        r = NZ * (self.nodes + 1) + NU * k + np.arange(NU)
        return np.hstack([z, r, np.full_like(k, self.n_w - 1)])

    def s_columns(self, k: np.ndarray) -> np.ndarray:
        """(len(k), NS): the ``w`` index of node ``k``'s sample coordinates (z, h->T)."""
        k = np.asarray(k)[:, None]
        return np.hstack([NZ * k + np.arange(NZ), np.full_like(k, self.n_w - 1)])

    def sample_row(self, q: int, k: np.ndarray, j: int) -> np.ndarray | None:
        """The ``g`` rows of sample row ``q`` (of :data:`SAMPLE_ROWS`) at sub-step ``j`` of
        intervals ``k`` (``j = 0``: the node ``k``); None where the table has no such row."""
        name = SAMPLE_ROWS[q]
        if name not in self.rows or (name == "pitch_between" and j == 0):
            return None
        start, m, k = self.rows[name].start, self.substeps, np.asarray(k)
        if j == 0:
            return start + k
        inner = (m - 1) * k + (j - 1)
        return start + inner if name == "pitch_between" else start + self.nodes + 1 + inner

    def h_scale(self, columns: np.ndarray) -> np.ndarray:
        """1 for every column but the final time's, 1 / N (``dh/dT``) for it."""
        return np.where(columns == self.n_w - 1, 1.0 / self.nodes, 1.0)


@dataclass
class Placement:
    """Entries ``(row, column) += coefficient * source[index]`` of a sparse matrix."""

    shape: tuple[int, int]
    rows: list[np.ndarray] = field(default_factory=list)
    cols: list[np.ndarray] = field(default_factory=list)
    sources: list[np.ndarray] = field(default_factory=list)
    coefficients: list[np.ndarray] = field(default_factory=list)

    def add(self, rows: np.ndarray | int, cols: np.ndarray | int, sources: np.ndarray | int,
            coefficients: np.ndarray | float = 1.0) -> None:
        """Place ``sources`` (indices into the source vector) at ``rows``, ``cols``
        (broadcast together)."""
        r, c, src = np.broadcast_arrays(rows, cols, sources)
        self.rows.append(r.ravel())
        self.cols.append(c.ravel())
        self.sources.append(src.ravel())
        self.coefficients.append(np.broadcast_to(coefficients, r.shape).ravel().astype(float))

    def matrix(self, source: ca.MX) -> ca.MX:
        """The sparse matrix of ``source``'s values placed (summed where they meet)."""
        rows, cols = np.concatenate(self.rows), np.concatenate(self.cols)
        sources, coefficients = np.concatenate(self.sources), np.concatenate(self.coefficients)
        sparsity = ca.Sparsity.triplet(*self.shape, rows.tolist(), cols.tolist())
        # CasADi orders the non-zeros column after column, row after row
        keys = cols.astype(np.int64) * self.shape[0] + rows
        nz = np.searchsorted(np.unique(keys), keys).tolist()
        gather = ca.DM.triplet(nz, sources.tolist(), coefficients, sparsity.nnz(),
                               source.numel())
        return ca.MX(sparsity, ca.mtimes(gather, source))


def _structure(sparsity: ca.Sparsity, upper: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The (row, column) of a block's structural non-zeros (``upper``: on and above the
    diagonal only)."""
    rows, cols = (np.asarray(v) for v in sparsity.get_triplet())
    keep = rows <= cols if upper else np.ones(len(rows), bool)
    return rows[keep], cols[keep]


def _unpack(layout: Layout, w: ca.MX) -> tuple[ca.MX, ca.MX, ca.MX]:
    n = layout.nodes
    Z = ca.reshape(w[:NZ * (n + 1)], NZ, n + 1)
    rates = ca.reshape(w[NZ * (n + 1):NZ * (n + 1) + NU * n], NU, n)
    return Z, rates, w[-1]


def _parameter_starts(layout: Layout) -> dict[str, int]:
    """Where the parameters' parts start in ``p`` (the OCP's ``params`` order)."""
    n, slots = layout.nodes, layout.slots
    starts, at = {}, 0
    for name, size in (("x_start", NX), ("u_start", NU), ("goal", 3), ("goal_r", 1),
                       ("normals", 3 * slots * (n + 1)), ("offsets", slots * (n + 1)),
                       ("drifts", slots * (n + 1)), ("terms", 5)):
        starts[name], at = at, at + size
    return starts


def _place_interval_rows(place: Placement, layout: Layout, symbolic: ca.Function,
                         source: dict[str, int]) -> None:
    """The interval blocks' entries: the gaps ``z_{k+1} - z_m(y_k)`` and the sample rows
    at the nodes (the last one's included) and between them."""
    n, m = layout.nodes, layout.substeps
    k = np.arange(n)
    ycol = layout.y_columns(k)
    gap_rows = layout.rows["dynamics_gaps"].start + NZ * k
    i, a = _structure(symbolic.sparsity_out(0))
    place.add(gap_rows[:, None] + i, ycol[:, a], source["gap"] + (NY * k[:, None] + a) * NZ + i,
              -layout.h_scale(ycol[:, a]))
    place.add(gap_rows[:, None] + np.arange(NZ), NZ * (k[:, None] + 1) + np.arange(NZ),
              source["one"])
    scol = layout.s_columns(np.arange(n + 1))
    for q, b in zip(*_structure(symbolic.sparsity_out(1)), strict=True):
        rows = layout.sample_row(int(q), np.arange(n + 1), 0)
        if rows is not None:
            sources = np.append(source["node"] + (NS * k + b) * 5 + q,
                                source["last"] + b * 5 + q)
            place.add(rows, scol[:, b], sources, layout.h_scale(scol[:, b]))
    for q, a in zip(*_structure(symbolic.sparsity_out(2)), strict=True):
        rows = layout.sample_row(int(q) % 5, k, int(q) // 5 + 1)
        if rows is not None:
            place.add(rows, ycol[:, a], source["inner"] + (NY * k + a) * 5 * (m - 1) + q,
                      layout.h_scale(ycol[:, a]))


def _place_linear_rows(place: Placement, layout: Layout, source: dict[str, int]) -> None:
    """The start's identity, the clearance half-spaces (their normals and drifts are
    parameters) and the goal's gradient."""
    n, slots, starts = layout.nodes, layout.slots, _parameter_starts(layout)
    place.add(layout.rows["initial_state"].start + np.arange(NZ), np.arange(NZ), source["one"])
    s_, c_ = np.meshgrid(np.arange(slots), np.arange(3), indexing="ij")
    nodes = np.arange(n + 1)[:, None, None]
    clear = layout.rows["clearance"].start + nodes * slots + s_[None]
    place.add(clear, NZ * nodes + c_[None],
              source["p"] + starts["normals"] + nodes * 3 * slots + 3 * s_[None] + c_[None])
    drift_rows = layout.rows["clearance"].start + nodes[:, :, 0] * slots + np.arange(slots)
    place.add(drift_rows, layout.n_w - 1,
              source["p"] + starts["drifts"] + nodes[:, :, 0] * slots + np.arange(slots), -1.0)
    place.add(np.full(3, layout.rows["goal"].start), NZ * n + np.arange(3),
              source["goal"] + np.arange(3))


def jacobian_function(layout: Layout, pieces: IntervalPieces, w: ca.MX, p: ca.MX,
                      g: ca.MX) -> ca.Function:
    """``nlp_jac_g: (x, p) -> (g, jac_g_x)`` of the NLP whose constraints are ``g``."""
    n = layout.nodes
    Z, rates, T = _unpack(layout, w)
    h, starts = T / n, _parameter_starts(layout)
    terms = p[starts["terms"]:starts["terms"] + 5]
    mapped = interval_jacobian(pieces, layout.substeps).map(n, "thread", 2)
    gap, node, inner = mapped(Z[:, :n], rates, ca.repmat(h, 1, n), ca.DM(np.arange(n)).T,
                              ca.repmat(terms, 1, n))
    last = ca.densify(pieces.compiled.sample(Z[:, n], h, n, terms)[1])
    goal = 2.0 * (Z[:3, n] - p[starts["goal"]:starts["goal"] + 3])
    blocks = [ca.vec(gap), ca.vec(node), ca.vec(inner), ca.vec(last), goal, p, ca.DM(1.0)]
    offsets = np.cumsum([0] + [int(b.numel()) for b in blocks])
    source = dict(zip(("gap", "node", "inner", "last", "goal", "p", "one"),
                      (int(o) for o in offsets[:-1]), strict=True))
    place = Placement((layout.n_g, layout.n_w))
    _place_interval_rows(place, layout, interval_jacobian(pieces, layout.substeps,
                                                          symbolic=True), source)
    _place_linear_rows(place, layout, source)
    jac = place.matrix(ca.vertcat(*blocks))
    return ca.Function("nlp_jac_g", [w, p], [g, jac], ["x", "p"], ["g", "jac_g_x"])


def _multipliers(layout: Layout) -> ca.DM:
    """(N (NZ + 5 m), n_g) selection of each interval's multipliers from ``lam_g``, interval
    after interval: the gap's (NZ), the node's sample rows (5), then the sub-steps' (5 each;
    zero where the table has no such row)."""
    n, m = layout.nodes, layout.substeps
    per = NZ + 5 * m
    k = np.arange(n)
    rows, cols = [(per * k[:, None] + np.arange(NZ)).ravel()], [
        (layout.rows["dynamics_gaps"].start + NZ * k[:, None] + np.arange(NZ)).ravel()]
    for j in range(m):
        for q in range(5):
            g_rows = layout.sample_row(q, k, j)
            if g_rows is not None:
                rows.append(per * k + LAM_NODE + 5 * j + q)
                cols.append(g_rows)
    r, c = np.concatenate(rows), np.concatenate(cols)
    return ca.DM.triplet(r.tolist(), c.tolist(), np.ones(len(r)), n * per, layout.n_g)


def hessian_function(layout: Layout, pieces: IntervalPieces, w: ca.MX, p: ca.MX,
                     energy: bool) -> ca.Function:
    """``nlp_hess_l: (x, p, lam_f, lam_g) -> triu_hess_gamma_x_x`` (module docstring;
    ``energy``: whether the cost has the propulsive energy term)."""
    n, m = layout.nodes, layout.substeps
    Z, rates, T = _unpack(layout, w)
    h, starts = T / n, _parameter_starts(layout)
    terms = p[starts["terms"]:starts["terms"] + 5]
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", layout.n_g)
    per = NZ + 5 * m
    lam = ca.reshape(ca.mtimes(_multipliers(layout), lam_g), per, n)
    weights = np.ones(n + 1) * energy
    weights[[0, -1]] *= 0.5
    mapped = interval_hessian(pieces, m).map(n, "thread", 2)
    blocks = mapped(Z[:, :n], rates, ca.repmat(h, 1, n), ca.DM(np.arange(n)).T,
                    lam[:NZ, :], lam[LAM_NODE:LAM_INNER, :],
                    ca.reshape(lam[LAM_INNER:, :], 5, (m - 1) * n), ca.repmat(lam_f, 1, n),
                    ca.DM(weights[:n]).T, ca.repmat(terms, 1, n))
    last_rows = [layout.sample_row(q, np.array([n]), 0) for q in range(5)]
    lam_last = ca.vertcat(*[0.0 if rows is None else lam_g[int(rows[0])] for rows in last_rows])
    last = ca.densify(pieces.compiled.sample_hessian(Z[:, n], h, n, terms, lam_last, lam_f, 1.0,
                                            weights[-1])[1])
    goal = 2.0 * lam_g[layout.rows["goal"].start]
    source = ca.vertcat(ca.vec(blocks), ca.vec(last), goal)
    at_last, at_goal = NY * NY * n, NY * NY * n + NS * NS
    place = Placement((layout.n_w, layout.n_w))
    k = np.arange(n)
    ycol = layout.y_columns(k)
    a, b = _structure(interval_hessian(pieces, m, symbolic=True).sparsity_out(0), upper=True)
    place.add(ycol[:, a], ycol[:, b], (NY * k[:, None] + b) * NY + a,
              layout.h_scale(ycol[:, a]) * layout.h_scale(ycol[:, b]))
    scol = layout.s_columns(np.array([n]))[0]
    a, b = _structure(pieces.symbolic.sample_hessian.sparsity_out(1), upper=True)
    place.add(scol[a], scol[b], at_last + b * NS + a,
              layout.h_scale(scol[a]) * layout.h_scale(scol[b]))
    place.add(NZ * n + np.arange(3), NZ * n + np.arange(3), np.full(3, at_goal))
    hess = place.matrix(source)
    return ca.Function("nlp_hess_l", [w, p, lam_f, lam_g], [hess],
                       ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
