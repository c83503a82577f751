"""Can the vehicle get from the start to the goal against the current at all?

A conservative check (a necessary condition) for a vehicle that makes ``speed`` m/s
through the water in any direction, in a current field constant in time: its ground
velocity is ``v_c(x) + w`` with ``|w| <= speed``.  It refutes goals no trajectory can
reach, and says nothing about obstacles, turning, depth rates or time.

The bounds are split into a regular grid of ``cells`` cells per axis; the current is
sampled at the cell centres and taken as constant over each cell (the *cell model*).
Two tests, each exact as a necessary condition in the cell model:

1. Flood fill from the start's cell over the 26-neighbourhood: a neighbour B of A is
   entered iff ``v_c(A) . e_AB + speed > 0`` (``e_AB`` the unit vector between the
   centres).  A trajectory crossing the face between A and B moves along the face's
   normal, so it needs exactly this; across an edge or a corner it moves along every
   face normal involved, so along their positive combination ``e_AB`` too.  The
   flooded cells contain every cell a trajectory inside the bounds can visit.
2. Cone test (when the goal's cell is flooded and the current in every flooded cell
   is stronger than ``speed``): ``goal - start`` is the integral of the ground
   velocity, so it lies in the convex cone of the achievable ground velocities (the
   balls ``B(v_c(A), speed)`` of the flooded cells A).  A direction ``d`` with
   ``d . (goal - start) > 0`` and ``v_c(A) . d + speed < 0`` in every flooded cell
   separates the goal from that cone: the vehicle's progress along ``d`` only ever
   falls.  It is searched for (:func:`separating_direction`); a found ``d`` is
   checked exactly, one not found means "reachable".  For a uniform current this is
   exact: the goal must lie within ``asin(speed / |v_c|)`` of the current's
   direction.

What it guarantees: in the cell model, a goal reported unreachable is unreachable by
every trajectory inside the bounds.  For a field that differs from its cell-centre
value by at most ``delta`` m/s within every cell, pass ``speed + delta`` to keep that
guarantee for the true field.  What it does not: a goal reported reachable may still
be unreachable (the cell model forgets where in a cell the vehicle is, so e.g. the
drift across a cross-current band is not weighed against the bounds), and current
features narrower than a cell are seen only through the centre samples.
"""

from __future__ import annotations

import itertools

import numpy as np

from rksp.dynamics.current import CurrentField

#: the 26 neighbour offsets (cells along north, east, depth)
OFFSETS = np.array([o for o in itertools.product((-1, 0, 1), repeat=3) if any(o)])
#: supergradient steps of the cone test, and its rounds of adding support points
CONE_STEPS = 400
CONE_ROUNDS = 30


def _cells(bounds_min: np.ndarray, bounds_max: np.ndarray, cells: int
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cell counts (3), cell sizes (3, m) and the centres (M, 3, m) in C order."""
    counts = np.full(3, cells)
    size = (bounds_max - bounds_min) / counts
    index = np.indices(tuple(counts.tolist())).reshape(3, -1).T
    return counts, size, bounds_min + (index + 0.5) * size


def _flat_index(point: np.ndarray, bounds_min: np.ndarray, size: np.ndarray,
                counts: np.ndarray) -> int:
    """The C-order index of the cell holding ``point`` (clipped into the grid)."""
    cell = np.clip(np.floor((point - bounds_min) / size).astype(np.int64), 0, counts - 1)
    return int(np.ravel_multi_index(tuple(cell), tuple(counts)))


def flood(velocities: np.ndarray, counts: np.ndarray, size: np.ndarray, speed: float,
          start: int) -> np.ndarray:
    """The cells reachable from cell ``start`` under the entry rule of test 1.

    Parameters
    ----------
    velocities : the current (m/s) at the cell centres, (M, 3) in C order of ``counts``.
    counts : cells per axis (3).
    size : cell size per axis (3, m).
    speed : the vehicle's speed through the water (m/s).
    start : the C-order index of the start cell.

    Returns
    -------
    (M,) bool: the flooded cells.
    """
    steps = OFFSETS * size
    directions = steps / np.linalg.norm(steps, axis=1, keepdims=True)
    allowed = (velocities @ directions.T + speed > 0.0).T          # (26, M)
    strides = np.array([counts[1] * counts[2], counts[2], 1])
    flat_steps = OFFSETS @ strides
    coords = np.indices(tuple(counts.tolist())).reshape(3, -1).T
    reached = np.zeros(len(velocities), dtype=bool)
    fresh = np.zeros_like(reached)
    reached[start] = True
    frontier = np.array([start])
    while frontier.size:
        target = coords[frontier][None, :, :] + OFFSETS[:, None, :]   # (26, k, 3)
        ok = np.all((target >= 0) & (target < counts), axis=2) & allowed[:, frontier]
        entered = (frontier[None, :] + flat_steps[:, None])[ok]
        fresh[entered[~reached[entered]]] = True
        frontier = np.flatnonzero(fresh)
        fresh[frontier] = False
        reached[frontier] = True
    return reached


def _margins(unit: np.ndarray, slack: np.ndarray, towards: np.ndarray, d: np.ndarray
             ) -> np.ndarray:
    """The least normalised margin ``min(-v_hat . d - speed / |v|, d . towards)`` of
    each candidate direction, ``d`` (D, 3) -> (D,)."""
    return np.minimum(np.min(-d @ unit.T - slack, axis=1), d @ towards)


def _ascend(velocities: np.ndarray, speed: float, towards: np.ndarray) -> np.ndarray | None:
    """A unit ``d`` of positive least margin (:func:`_margins`) for a few ``velocities``
    (m/s), or None: the best point of the great circle from against their mean towards
    the goal (where it lies for a uniform current), then projected supergradient
    ascent."""
    norms = np.linalg.norm(velocities, axis=1)
    unit, slack = velocities / norms[:, None], speed / norms
    mean = np.mean(unit, axis=0)
    against = -mean / max(float(np.linalg.norm(mean)), 1e-12)
    across = towards - (towards @ against) * against
    across /= max(float(np.linalg.norm(across)), 1e-12)
    tilt = np.linspace(0.0, np.pi, 181)[:, None]
    circle = np.cos(tilt) * against + np.sin(tilt) * across
    d = circle[int(np.argmax(_margins(unit, slack, towards, circle)))]
    for step in range(CONE_STEPS):
        margins = -unit @ d - slack
        worst = int(np.argmin(margins))
        if min(float(margins[worst]), float(towards @ d)) > 1e-9:
            return np.asarray(d)
        gradient = -unit[worst] if margins[worst] < towards @ d else towards
        d = d + 0.3 / np.sqrt(step + 1.0) * (gradient - (gradient @ d) * d)
        d /= np.linalg.norm(d)
    return None


def separating_direction(velocities: np.ndarray, speed: float, displacement: np.ndarray
                         ) -> np.ndarray | None:
    """Test 2: a unit ``d`` with ``d . displacement > 0`` and ``v . d + speed < 0`` for
    every row ``v`` of ``velocities`` (m/s), or None when none was found.

    Searched (:func:`_ascend`) on a few support points of the velocities (the extreme
    ones along the 26 neighbour directions), checked on all of them; the most violated
    one joins the support points until the check holds, for at most
    :data:`CONE_ROUNDS` rounds.
    """
    distance = float(np.linalg.norm(displacement))
    if distance == 0.0 or np.min(np.linalg.norm(velocities, axis=1)) <= speed:
        return None
    support = list(np.unique(np.argmax(velocities @ OFFSETS.T, axis=0)))
    for _ in range(CONE_ROUNDS):
        d = _ascend(velocities[support], speed, displacement / distance)
        if d is None:
            return None
        violation = velocities @ d + speed
        worst = int(np.argmax(violation))
        if violation[worst] < 0.0:
            return d
        support.append(worst)
    return None


def goal_reachable(field: CurrentField, start: np.ndarray, goal: np.ndarray,
                   bounds_min: np.ndarray, bounds_max: np.ndarray, speed: float,
                   cells: int = 40) -> tuple[bool, str]:
    """Whether the goal may be reachable against the current (module docstring).

    Parameters
    ----------
    field : the current.
    start, goal : positions (3, m, NED); clipped into the bounds.
    bounds_min, bounds_max : the box the vehicle stays in (3, m), ``max > min``.
    speed : the vehicle's speed through the water (m/s, > 0).
    cells : cells per axis of the fill's grid (>= 1).

    Returns
    -------
    ``(True, "")`` unless the goal is refuted, else ``(False, reason)``.  True at once,
    without a fill, when the current is everywhere slower than ``speed``.
    """
    low, high = np.asarray(bounds_min, float), np.asarray(bounds_max, float)
    if speed <= 0.0 or cells < 1 or np.any(high <= low):
        raise ValueError("needs speed > 0, cells >= 1 and bounds_max > bounds_min")
    if field.max_speed < speed:
        return True, ""
    counts, size, centres = _cells(low, high, cells)
    velocities = field.at(centres)
    start_p, goal_p = np.clip(start, low, high), np.clip(goal, low, high)
    reached = flood(velocities, counts, size, speed,
                    _flat_index(start_p, low, size, counts))
    strengths = np.linalg.norm(velocities[reached], axis=1)
    if not reached[_flat_index(goal_p, low, size, counts)]:
        return False, (f"the goal is unreachable: the current (up to {strengths.max():.3g}"
                       f" m/s) is stronger than the vehicle's {speed:.3g} m/s through the "
                       "water between the start and the goal")
    if separating_direction(velocities[reached], speed, goal_p - start_p) is not None:
        lowest, highest = f"{strengths.min():.3g}", f"{strengths.max():.3g}"
        spread = lowest if lowest == highest else f"{lowest} to {highest}"
        return False, (f"the goal is unreachable: wherever the vehicle can get, the current "
                       f"({spread} m/s) is stronger than its {speed:.3g} m/s through the "
                       "water and carries it away from the goal's direction")
    return True, ""
