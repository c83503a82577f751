"""The harbour family: about 800 obstacles of the shapes a port puts in the water.

Extent 1200 m (x, north) by 1000 m (y, east) by 30 m deep; the shore is the north
edge.  From the south:

- an anchorage of mooring buoys (a sphere at the surface and its chain, a thin
  full-depth cylinder) and seabed rocks, outside the breakwater;
- a breakwater across the whole width at x = 300-320 m, of 20 m armour blocks, with one
  entrance 120 m wide (y = 440-560 m);
- a basin with five piers running south from the quay (x = 1000-1200 m): each a deck
  (a box down to 1.5 m depth) on two rows of piles (radius 0.4 m, every 8 m, full
  depth), with moored hulls (40 x 10 m, draught 6 m: a vehicle can pass under them)
  along both sides, and more buoys and rocks in the basin.

Start outside the breakwater heading north at 10 m depth; the goal is at a berth
between the third and fourth piers.  Generated here, seeded; buoys and rocks keep away
from the entrance lane and from each other.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bench.harness.families import _frame, _round

PIERS_Y = (150.0, 330.0, 510.0, 690.0, 870.0)   # m, pier centre lines
PIER_X = (700.0, 1000.0)                          # m, pier from its head to the quay
DEPTH = 30.0


def _pier(k: int, y: float, rng: np.random.Generator) -> list[dict[str, Any]]:
    x0, x1 = PIER_X
    items: list[dict[str, Any]] = [
        {"id": f"deck{k}", "type": "box", "center": [(x0 + x1) / 2, y, -0.25],
         "size": [x1 - x0, 12.0, 3.5], "yaw": 0.0}]
    for side in (-5.0, 5.0):
        for i, x in enumerate(np.arange(x0 + 2.0, x1, 8.0)):
            items.append({"id": f"pile{k}-{'we'[side > 0]}{i}", "type": "cylinder",
                          "center": [round(float(x), 3), y + side, DEPTH / 2 + 0.5],
                          "radius": 0.4, "height": DEPTH + 3.0})
    for side in (-12.0, 12.0):
        for i, x in enumerate(np.arange(x0 + 30.0, x1 - 20.0, 48.0)):
            if rng.uniform() < 0.25:
                continue   # an empty berth
            items.append({"id": f"hull{k}-{'we'[side > 0]}{i}", "type": "box",
                          "center": _round([x + rng.uniform(-3, 3), y + side, 2.0]),
                          "size": [40.0, 10.0, 8.0], "yaw": 0.0})
    return items


def _scatter(rng: np.random.Generator, count: int, low: list[float], high: list[float],
             taken: list[np.ndarray], spacing: float) -> list[np.ndarray]:
    """``count`` points in the box, ``spacing`` m from every taken point and off the
    entrance lane (y 420-580 m between x 150 and 450 m)."""
    points: list[np.ndarray] = []
    while len(points) < count:
        p = rng.uniform(low, high)
        if 150.0 < p[0] < 450.0 and 420.0 < p[1] < 580.0:
            continue
        if any(np.linalg.norm(p[:2] - q[:2]) < spacing for q in taken):
            continue
        taken.append(p)
        points.append(p)
    return points


def _buoys_and_rocks(rng: np.random.Generator, region: tuple[list[float], list[float]],
                     name: str, buoys: int, rocks: int, taken: list[np.ndarray]
                     ) -> list[dict[str, Any]]:
    items: list[dict[str, Any]] = []
    for i, p in enumerate(_scatter(rng, buoys, *region, taken, 35.0)):
        items.append({"id": f"{name}-buoy{i}", "type": "sphere",
                      "center": _round([p[0], p[1], 0.5]), "radius": 1.2})
        items.append({"id": f"{name}-chain{i}", "type": "cylinder",
                      "center": _round([p[0], p[1], DEPTH / 2]), "radius": 0.15,
                      "height": DEPTH})
    for i, p in enumerate(_scatter(rng, rocks, *region, taken, 20.0)):
        radius = float(rng.uniform(2.0, 6.0))
        items.append({"id": f"{name}-rock{i}", "type": "sphere",
                      "center": _round([p[0], p[1], DEPTH - radius / 2]),
                      "radius": round(radius, 3)})
    return items


def harbour(seed: int = 0) -> dict[str, Any]:
    """The harbour (module docstring): 5 piers, a breakwater with one entrance."""
    rng = np.random.default_rng(seed)
    sc = _frame("harbour", "a harbour: breakwater with one 120 m entrance, five piers on"
                " piles with moored hulls (draught 6 m), buoys on chains, rocks"
                f" (generated, seed {seed})", ([0.0, 0.0, 0.0], [1200.0, 1000.0, DEPTH]),
                [60.0, 500.0, 10.0], 0.0, [880.0, 600.0, 12.0])
    obstacles: list[dict[str, Any]] = [
        {"id": "quay", "type": "box", "center": [1100.0, 500.0, DEPTH / 2],
         "size": [200.0, 1200.0, DEPTH + 10.0], "yaw": 0.0}]
    for i, y in enumerate(np.arange(-90.0, 1100.0, 20.0)):
        if 430.0 < y < 570.0:
            continue   # the entrance
        obstacles.append({"id": f"breakwater{i}", "type": "box",
                          "center": [310.0, float(y), DEPTH / 2],
                          "size": [20.0, 20.0, DEPTH + 10.0], "yaw": 0.0})
    for k, y in enumerate(PIERS_Y):
        obstacles.extend(_pier(k, y, rng))
    taken = [np.array([60.0, 500.0, 0.0]), np.array([880.0, 600.0, 0.0])]
    taken += [np.array([x, y, 0.0]) for y in PIERS_Y for x in np.arange(680.0, 1000.0, 10.0)]
    obstacles += _buoys_and_rocks(rng, ([20.0, 20.0, 0.0], [280.0, 980.0, 0.0]), "outer",
                                  80, 50, taken)
    obstacles += _buoys_and_rocks(rng, ([340.0, 20.0, 0.0], [690.0, 980.0, 0.0]), "basin",
                                  25, 40, taken)
    sc["obstacles"] = obstacles
    return sc
