"""Generated scenario families: what the public scenarios do not stress.

Each builder returns a scenario in the project's format (``docs/scenario-format.md``),
so every planner reads it through ``build_problem``; each is seeded
(``numpy.random.default_rng(seed)``) and generated here, never read from a file.

- :func:`forest`: 10,000 pillars (vertical cylinders, radius 1-1.5 m) on a jittered
  12.5 m lattice (neighbours 7.5-17.5 m apart), from 1 m below the surface to the
  seabed, so no way over them keeps the 2 m depth margin and the clearance; a winding
  corridor 50 m wide (a sine of 200 m amplitude, radius of curvature >= 180 m) is the
  only way a vehicle turning on a 31 m radius gets through.
- :func:`ridge`: a ridge hanging from the surface to 40 m depth across the whole width,
  and a seabed ridge below it from 65 m down: the only way past is between them, below
  the hanging ridge, a 30 m dive from the start's depth and back.
- :func:`clutter`: ``count`` random spheres, vertical cylinders and yawed boxes (the
  same size distribution for every count) in the public scenarios' 1000 x 1000 x 100 m
  extent, none within 40 m of the start or the goal: the cost curve.

The harbour (about 800 obstacles) has its own module, :mod:`bench.harness.harbour`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

CLEARANCE = 2.0
SPEED = 1.54


def _frame(name: str, description: str, bounds: tuple[list[float], list[float]],
           start: list[float], yaw: float, goal: list[float]) -> dict[str, Any]:
    return {"name": name, "description": description,
            "bounds": {"min": bounds[0], "max": bounds[1]},
            "start": {"position": start, "yaw": yaw, "pitch": 0.0, "speed": SPEED},
            "goal": {"position": goal, "radius": 10.0},
            "obstacles": [], "unknown_obstacles": [], "moving_obstacles": [],
            "clearance": CLEARANCE}


def _round(values: np.ndarray | list[float]) -> list[float]:
    return [round(float(v), 3) for v in values]


def forest(seed: int = 0, count: int = 10_000) -> dict[str, Any]:
    """The dense forest (module docstring) with exactly ``count`` pillars."""
    rng = np.random.default_rng(seed)
    size, depth, spacing = 1300.0, 40.0, 12.5
    amplitude, half_width = 200.0, 25.0

    def centre_y(x: np.ndarray) -> np.ndarray:
        return size / 2 + amplitude * np.sin(2 * np.pi * (x - 30.0) / (size - 60.0))

    line_x = np.arange(0.0, size + 1.0, 1.0)
    line = np.column_stack([line_x, centre_y(line_x)])
    lattice = np.arange(spacing / 2, size, spacing)
    xs, ys = np.meshgrid(lattice, lattice, indexing="ij")
    points = np.column_stack([xs.ravel(), ys.ravel()])
    points += rng.uniform(-2.5, 2.5, points.shape)
    radii = rng.uniform(1.0, 1.5, len(points))
    near = np.full(len(points), np.inf)
    for chunk in np.array_split(np.arange(len(points)), 40):
        d = np.linalg.norm(points[chunk, None, :] - line[None, :, :], axis=2)
        near[chunk] = d.min(axis=1)
    keep = np.nonzero(near - radii > half_width)[0]
    if len(keep) < count:
        raise ValueError(f"forest: only {len(keep)} pillars fit outside the corridor")
    keep = np.sort(rng.choice(keep, count, replace=False))
    x0, x1 = 30.0, size - 30.0
    y0, y1 = float(centre_y(np.array([x0]))[0]), float(centre_y(np.array([x1]))[0])
    slope = amplitude * 2 * np.pi / (size - 60.0)
    sc = _frame("forest", f"{count} pillars (radius 1-1.5 m) on a jittered 12.5 m lattice,"
                " 1 m below the surface to the seabed; a winding corridor 50 m wide is the"
                f" only way through (generated, seed {seed})",
                ([0.0, 0.0, 0.0], [size, size, depth]), [x0, y0, 15.0],
                math.atan2(slope, 1.0), [x1, y1, 15.0])
    height = depth + 10.0 - 1.0
    sc["obstacles"] = [{"id": f"p{i}", "type": "cylinder",
                        "center": _round([points[k, 0], points[k, 1], 1.0 + height / 2]),
                        "radius": round(float(radii[k]), 3), "height": height}
                       for i, k in enumerate(keep)]
    return sc


def ridge(seed: int = 0) -> dict[str, Any]:
    """The 3-D case (module docstring), with 20 boulders scattered on either side."""
    rng = np.random.default_rng(seed)
    length, width, depth = 1000.0, 400.0, 80.0
    sc = _frame("ridge", "a ridge hanging from the surface to 40 m depth across the whole"
                " width, a seabed ridge from 65 m down below it: the only way past is"
                f" between them, below the hanging ridge (generated, seed {seed})",
                ([0.0, 0.0, 0.0], [length, width, depth]), [50.0, width / 2, 10.0], 0.0,
                [950.0, width / 2, 10.0])
    obstacles: list[dict[str, Any]] = [
        {"id": "hanging-ridge", "type": "box", "center": [500.0, width / 2, 15.0],
         "size": [40.0, width + 200.0, 50.0], "yaw": 0.0},
        {"id": "seabed-ridge", "type": "box", "center": [500.0, width / 2, 77.5],
         "size": [60.0, width + 200.0, 25.0], "yaw": 0.0}]
    for i in range(20):
        x = rng.uniform(150.0, 400.0) if i % 2 else rng.uniform(600.0, 850.0)
        centre = [x, rng.uniform(40.0, width - 40.0), rng.uniform(20.0, 70.0)]
        obstacles.append({"id": f"boulder{i}", "type": "sphere", "center": _round(centre),
                          "radius": round(float(rng.uniform(5.0, 12.0)), 3)})
    sc["obstacles"] = obstacles
    return sc


def _clutter_obstacle(rng: np.random.Generator, ident: str, centre: np.ndarray
                      ) -> dict[str, Any]:
    kind = rng.choice(["sphere", "cylinder", "box"])
    if kind == "sphere":
        return {"id": ident, "type": "sphere", "center": _round(centre),
                "radius": round(float(rng.uniform(1.5, 4.0)), 3)}
    if kind == "cylinder":
        return {"id": ident, "type": "cylinder", "center": _round(centre),
                "radius": round(float(rng.uniform(1.0, 3.0)), 3),
                "height": round(float(rng.uniform(5.0, 30.0)), 3)}
    return {"id": ident, "type": "box", "center": _round(centre),
            "size": _round(rng.uniform(2.0, 8.0, 3)),
            "yaw": round(float(rng.uniform(-math.pi, math.pi)), 4)}


def clutter(count: int, seed: int = 0) -> dict[str, Any]:
    """``count`` random obstacles in the 1000 x 1000 x 100 m extent (module docstring)."""
    if count < 0:
        raise ValueError(f"count must be >= 0, got {count}")
    rng = np.random.default_rng(seed)
    start, goal = np.array([60.0, 60.0, 40.0]), np.array([940.0, 940.0, 60.0])
    sc = _frame(f"clutter-{count}", f"{count} random spheres, cylinders and boxes (1.5-8 m)"
                f" in 1000 x 1000 x 100 m (generated, seed {seed})",
                ([0.0, 0.0, 0.0], [1000.0, 1000.0, 100.0]), _round(start), math.pi / 4,
                _round(goal))
    obstacles: list[dict[str, Any]] = []
    while len(obstacles) < count:
        centre = rng.uniform([0.0, 0.0, 0.0], [1000.0, 1000.0, 100.0])
        if min(np.linalg.norm(centre - start), np.linalg.norm(centre - goal)) < 40.0:
            continue
        obstacles.append(_clutter_obstacle(rng, f"o{len(obstacles)}", centre))
    sc["obstacles"] = obstacles
    return sc
