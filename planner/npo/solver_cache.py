"""The built solvers of a process: one per OCP shape, cached, and what a build costs.

Building the multiple-shooting solver of a shape (:class:`MultipleShootingOCP`)
cannot be interrupted, so :func:`build_estimate_s` says beforehand about how
long it takes, and :mod:`rksp.planner.npo.refine` does not start a build that
would run past its deadline.
"""

from __future__ import annotations

from functools import lru_cache

from rksp.planner.npo.derivatives import pieces_compiled
from rksp.planner.npo.ocp import W_FIN, W_RATE, MultipleShootingOCP, OCPShape

#: the shapes whose solvers this process has built (an evicted one stays listed)
_BUILT: set[OCPShape] = set()


@lru_cache(maxsize=16)
def ocp_for(shape: OCPShape) -> MultipleShootingOCP:
    """The cached solver of a shape (built on first use; room for a worker's warm
    whole-plan shapes beside the re-planning sections' own)."""
    _BUILT.add(shape)
    return MultipleShootingOCP(shape)


def ocp_built(shape: OCPShape) -> bool:
    """Whether this process has built the solver of ``shape`` (so :func:`ocp_for` takes
    it from the cache, unless it was evicted since)."""
    return shape in _BUILT


#: s, compiling an interval's pieces the first time on a machine (13 s measured on a
#: 2-core Xeon, with room for a loaded one)
PIECES_COMPILE_S = 20.0


def build_estimate_s(shape: OCPShape) -> float:
    """s, about how long building the solver of ``shape`` takes: 0 when this process has
    built it, else the NLP's construction (0.52-0.56 s measured at 320 intervals on a
    2-core Xeon) plus, when its compiled pieces are not in the cache yet,
    ``PIECES_COMPILE_S``."""
    if ocp_built(shape):
        return 0.0
    estimate = 0.3 + 0.001 * shape.nodes
    if shape.compiled_derivatives and not pieces_compiled(
            shape.vehicle, shape.current, shape.substeps, W_FIN, W_RATE):
        estimate += PIECES_COMPILE_S
    return estimate
