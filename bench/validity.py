"""Cost of path validity checks against the number of obstacles (FCL broad phase).

Run: ``.venv/bin/python -m bench.validity``.  Prints microseconds per 30 m
edge check for 10, 100 and 1000 spheres in the same 1 km cube, and the
ratio to the 10-obstacle case: with the broad phase, 100x the obstacles
costs far less than 100x the time.
"""

from __future__ import annotations

import time

import numpy as np

from rksp.planner.core.scenario import parse_obstacle
from rksp.planner.core.validity import ValidityChecker


def edge_check_time(n_obstacles: int, rng: np.random.Generator, repeats: int = 400) -> float:
    """Mean seconds per 30 m edge check among ``n_obstacles`` random spheres."""
    obstacles = [parse_obstacle({"id": f"o{i}", "type": "sphere",
                                 "center": rng.uniform(-450, 450, 3).tolist(), "radius": 3.0},
                                f"o{i}") for i in range(n_obstacles)]
    checker = ValidityChecker(obstacles, 2.0, np.full(3, -500.0), np.full(3, 500.0))
    starts = rng.uniform(-400, 400, (repeats, 3))
    paths = [np.linspace(p, p + np.array([30.0, 0, 0]), 200) for p in starts]
    started = time.perf_counter()
    for path in paths:
        checker.valid_prefix(path)
    return (time.perf_counter() - started) / repeats


def main() -> None:
    rng = np.random.default_rng(0)
    base = edge_check_time(10, rng)
    print(f"{'obstacles':>10} {'us/edge':>10} {'ratio to 10':>12}")
    for n in (10, 100, 1000):
        t = edge_check_time(n, rng)
        print(f"{n:>10} {1e6 * t:10.1f} {t / base:12.2f}")


if __name__ == "__main__":
    main()
