"""Shortest paths on a 3-D occupancy grid: ``astar.c`` compiled once and called by ctypes.

The C source beside this module is compiled with the system C compiler (``$CC``,
``cc``, ``gcc`` or ``clang``: the project needs one already, for the closed-loop
step) into the project's compiled-code cache (:func:`rksp.dynamics.compiled.cache_dir`),
named by a hash of the source, so a machine compiles it once.  Pure Python A* over
the millions of cells the reference needs would take minutes per scenario.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
from functools import lru_cache
from pathlib import Path

import numpy as np

from rksp.dynamics.compiled import cache_dir

SOURCE = Path(__file__).with_name("astar.c")
FLAGS = ("-O2", "-fPIC", "-shared")


class GridSearchError(RuntimeError):
    """The grid search could not run (no compiler, a compile error, out of memory)."""


def _compiler() -> str:
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return candidate
    raise GridSearchError("no C compiler found (set CC): the reference path needs one")


@lru_cache(maxsize=1)
def _library() -> ctypes.CDLL:
    text = SOURCE.read_bytes()
    compiler = _compiler()
    digest = hashlib.sha256(text + " ".join((compiler, *FLAGS)).encode()).hexdigest()[:16]
    target = cache_dir() / f"bench_astar-{digest}.so"
    if not target.exists():
        partial = target.with_suffix(f".{os.getpid()}.tmp")
        done = subprocess.run([compiler, *FLAGS, str(SOURCE), "-o", str(partial), "-lm"],
                              capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise GridSearchError(f"compiling {SOURCE.name} failed: {done.stderr.strip()[:500]}")
        partial.replace(target)
    library = ctypes.CDLL(str(target))
    library.grid_astar.restype = ctypes.c_int
    library.grid_astar.argtypes = [
        ctypes.c_void_p, ctypes.c_int, ctypes.c_int, ctypes.c_int,
        ctypes.c_double, ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_int,
        ctypes.c_void_p, ctypes.c_int]
    return library


def shortest_cells(blocked: np.ndarray, spacing: tuple[float, float, float],
                   start: tuple[int, int, int], goal: tuple[int, int, int]
                   ) -> np.ndarray | None:
    """The cells (K, 3) of a shortest 26-connected path from ``start`` to ``goal``.

    Parameters
    ----------
    blocked : (nx, ny, nz) booleans, True where the path may not go.
    spacing : cell edge lengths (m) along x, y, z: the step costs.
    start, goal : cell indices (i, j, k), both free.

    Returns
    -------
    The path's cell indices, start first; None when the goal is unreachable.
    """
    nx, ny, nz = blocked.shape
    for name, cell in (("start", start), ("goal", goal)):
        if not all(0 <= c < n for c, n in zip(cell, blocked.shape, strict=True)):
            raise ValueError(f"{name} cell {cell} is outside the grid {blocked.shape}")
        if blocked[cell]:
            raise ValueError(f"{name} cell {cell} is blocked")
    # C order (i fastest): transpose to (nz, ny, nx) before flattening
    flat = np.ascontiguousarray(blocked.transpose(2, 1, 0), dtype=np.uint8)
    capacity = nx + ny + nz + 16
    while True:
        path = np.empty(capacity, dtype=np.int32)
        count = _library().grid_astar(
            flat.ctypes.data, nx, ny, nz, *map(float, spacing),
            _index(start, nx, ny), _index(goal, nx, ny), path.ctypes.data, capacity)
        if count == -2:
            capacity *= 8
            continue
        if count == -3:
            raise GridSearchError(f"out of memory searching a grid of {blocked.size} cells")
        if count < 0:
            return None
        cells = path[:count].astype(np.int64)
        return np.column_stack([cells % nx, (cells // nx) % ny, cells // (nx * ny)])


def _index(cell: tuple[int, int, int], nx: int, ny: int) -> int:
    return int(cell[0] + nx * (cell[1] + ny * cell[2]))
