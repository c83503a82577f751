"""Ocean current fields: the water's velocity (NED, m/s) as a function of position.

Four frozen, hashable field types share one interface (:class:`CurrentField`):
``symbolic(position)`` for the CasADi model and the OCP, ``at(positions)`` for numpy,
``max_speed`` (an upper bound of the water's speed over the whole field) and
``is_still``.  Positions are NED metres, ``z`` the depth (positive down).

- :data:`STILL_WATER`: zero everywhere (the default of every scenario).
- :class:`UniformCurrent`: one velocity everywhere.
- :class:`DepthProfile`: velocity components interpolated linearly in depth between
  knots and held constant above the first and below the last.  Components, not speed
  and direction, are interpolated, so the direction never wraps the wrong way round.
  Symbolically a sum of clamped ramps in ``z``: plain SX, generates C.
- :class:`GriddedCurrent`: trilinear on a regular grid, the query point clamped to the
  grid box (no extrapolation).  Symbolically a CasADi ``linear`` interpolant, values
  embedded (generates C; about 1.5 s to compile 10^5 nodes).  First derivatives are
  exact inside a cell, but CasADi takes the interpolant's Jacobian as piecewise
  constant: an exact Hessian sees no curvature of the field.  Equality and hash go by
  a sha256 digest of the content, so ``functools.lru_cache`` keys on it cheaply.

:func:`relative_velocity` gives the body-frame velocity through the water,
``nu_r[0:3] = nu[0:3] - J1(phi, theta, psi)^T v_c(position)`` (Fossen).
"""

from __future__ import annotations

import hashlib
import itertools
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from rksp.dynamics.state import ATTITUDE, NX, POSITION, VELOCITY, Expr


def _constant(values: np.ndarray, like: Expr) -> Expr:
    """``values`` (3) as a 3x1 CasADi constant of the type of ``like`` (SX, MX or DM)."""
    constant = ca.DM(np.asarray(values, dtype=float).reshape(3, 1))
    for kind in (ca.SX, ca.MX):
        if isinstance(like, kind):
            return kind(constant)
    return constant


def _triple(values: Any, what: str) -> tuple[float, float, float]:
    array = np.asarray(values, dtype=float)
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise ValueError(f"{what} must be 3 finite numbers, got {values!r}")
    return float(array[0]), float(array[1]), float(array[2])


class CurrentField(ABC):
    """The water's velocity (NED, m/s) over positions (NED, m; z = depth, down)."""

    kind: ClassVar[str]

    @abstractmethod
    def symbolic(self, position: Expr) -> Expr:
        """The 3x1 water velocity (m/s) at ``position`` (3x1 SX/MX, NED m)."""

    @abstractmethod
    def _at(self, positions: np.ndarray) -> np.ndarray:
        """The (N, 3) velocities (m/s) at (N, 3) positions (m)."""

    @property
    @abstractmethod
    def max_speed(self) -> float:
        """An upper bound (m/s) of the water's speed over the whole field."""

    @property
    def is_still(self) -> bool:
        """Whether the water is at rest everywhere."""
        return self.max_speed == 0.0

    def at(self, positions: np.ndarray) -> np.ndarray:
        """The water velocity (m/s, NED) at ``positions`` (m): (N, 3) -> (N, 3), or a
        single position (3,) -> (3,)."""
        array = np.asarray(positions, dtype=float)
        if array.shape == (3,):
            return self._at(array.reshape(1, 3))[0]
        if array.ndim != 2 or array.shape[1] != 3:
            raise ValueError(f"positions must be (N, 3) or (3,), got shape {array.shape}")
        return self._at(array)


@dataclass(frozen=True)
class StillWater(CurrentField):
    """Water at rest everywhere (use :data:`STILL_WATER`)."""

    kind: ClassVar[str] = "still"

    def symbolic(self, position: Expr) -> Expr:
        """Zero (3x1, of the type of ``position``)."""
        return _constant(np.zeros(3), position)

    def _at(self, positions: np.ndarray) -> np.ndarray:
        return np.zeros((positions.shape[0], 3))

    @property
    def max_speed(self) -> float:
        """Zero."""
        return 0.0


#: Water at rest: the current of a scenario without one.
STILL_WATER = StillWater()


@dataclass(frozen=True)
class UniformCurrent(CurrentField):
    """One water velocity ``velocity`` (m/s, NED) everywhere."""

    velocity: tuple[float, float, float]
    kind: ClassVar[str] = "uniform"

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity", _triple(self.velocity, "velocity"))

    def symbolic(self, position: Expr) -> Expr:
        """The velocity (3x1 constant, of the type of ``position``)."""
        return _constant(np.array(self.velocity), position)

    def _at(self, positions: np.ndarray) -> np.ndarray:
        return np.tile(np.array(self.velocity), (positions.shape[0], 1))

    @property
    def max_speed(self) -> float:
        """The speed of the velocity (m/s)."""
        return float(np.linalg.norm(self.velocity))


@dataclass(frozen=True)
class DepthProfile(CurrentField):
    """Water velocity varying with depth only.

    Parameters
    ----------
    depths : knot depths (m, positive down), strictly increasing, at least one.
    velocities : the NED velocity (m/s) at each knot; linear in between, held constant
        above the first and below the last knot.
    """

    depths: tuple[float, ...]
    velocities: tuple[tuple[float, float, float], ...]
    kind: ClassVar[str] = "depth_profile"

    def __post_init__(self) -> None:
        depths = tuple(float(d) for d in self.depths)
        velocities = tuple(_triple(v, "each velocity") for v in self.velocities)
        if not depths or len(depths) != len(velocities):
            raise ValueError("a depth profile needs one velocity per depth, at least one")
        if not all(np.isfinite(depths)) or any(b <= a for a, b in itertools.pairwise(depths)):
            raise ValueError(f"depths must be finite and strictly increasing, got {depths}")
        object.__setattr__(self, "depths", depths)
        object.__setattr__(self, "velocities", velocities)

    def symbolic(self, position: Expr) -> Expr:
        """Piecewise linear in ``position[2]``: the first knot's velocity plus one ramp
        per layer, clamped to [0, 1]."""
        z = position[2]
        knots = np.array(self.velocities)
        out = _constant(knots[0], position)
        for k in range(len(self.depths) - 1):
            step = knots[k + 1] - knots[k]
            if not np.any(step):
                continue
            ramp = (z - self.depths[k]) / (self.depths[k + 1] - self.depths[k])
            out = out + ca.fmin(ca.fmax(ramp, 0.0), 1.0) * ca.DM(step)
        return out

    def _at(self, positions: np.ndarray) -> np.ndarray:
        knots = np.array(self.velocities)
        return np.stack([np.interp(positions[:, 2], self.depths, knots[:, i])
                         for i in range(3)], axis=1)

    @property
    def max_speed(self) -> float:
        """The largest knot speed (m/s): exact, as speed is convex along each layer."""
        return float(np.max(np.linalg.norm(np.array(self.velocities), axis=1)))


@dataclass(frozen=True, eq=False)
class GriddedCurrent(CurrentField):
    """Water velocity on a regular grid, trilinear in between, clamped to the grid box.

    Parameters
    ----------
    origin : the position (m, NED) of node (0, 0, 0).
    spacing : the node spacing (m) along north, east and depth, positive.
    shape : nodes (nn, ne, nd) along north, east and depth, at least 2 each.
    values : the NED velocities (m/s) at the nodes, reshapeable to (nn, ne, nd, 3);
        node (i, j, k) lies at ``origin + (i, j, k) * spacing``.  Kept as a read-only
        float64 copy.
    """

    origin: tuple[float, float, float]
    spacing: tuple[float, float, float]
    shape: tuple[int, int, int]
    values: np.ndarray = field(repr=False)
    digest: str = field(init=False, default="")
    kind: ClassVar[str] = "grid"

    def __post_init__(self) -> None:
        origin = _triple(self.origin, "origin")
        spacing = _triple(self.spacing, "spacing")
        shape = tuple(int(n) for n in self.shape)
        if min(spacing) <= 0.0:
            raise ValueError(f"spacing must be positive, got {spacing}")
        if len(shape) != 3 or min(shape) < 2:
            raise ValueError(f"shape must be 3 node counts of at least 2, got {self.shape}")
        values = np.array(self.values, dtype=float).reshape(*shape, 3)
        if not np.all(np.isfinite(values)):
            raise ValueError("grid values must be finite")
        values.flags.writeable = False
        content = hashlib.sha256()
        for part in (np.array(origin), np.array(spacing), np.array(shape, dtype=np.int64),
                     values):
            content.update(np.ascontiguousarray(part).tobytes())
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "spacing", spacing)
        object.__setattr__(self, "shape", shape)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "digest", content.hexdigest())

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)   # unpickled arrays come back writeable
        self.values.flags.writeable = False

    def __eq__(self, other: object) -> bool:
        return isinstance(other, GriddedCurrent) and other.digest == self.digest

    def __hash__(self) -> int:
        return hash(self.digest)

    @cached_property
    def _axes(self) -> list[np.ndarray]:
        return [self.origin[i] + self.spacing[i] * np.arange(self.shape[i]) for i in range(3)]

    @cached_property
    def _interpolant(self) -> ca.Function:
        # CasADi's layout: the output index fastest, then the grid axes column-major
        flat = np.transpose(self.values, (3, 0, 1, 2)).ravel(order="F")
        return ca.interpolant(f"current_{self.digest[:12]}", "linear", self._axes, flat)

    def symbolic(self, position: Expr) -> Expr:
        """The trilinear interpolant at ``position`` clamped to the grid box (3x1)."""
        low = ca.DM([axis[0] for axis in self._axes])
        high = ca.DM([axis[-1] for axis in self._axes])
        return self._interpolant(ca.fmin(ca.fmax(position, low), high))

    def _at(self, positions: np.ndarray) -> np.ndarray:
        n = np.array(self.shape)
        cell = (positions - np.array(self.origin)) / np.array(self.spacing)
        cell = np.clip(cell, 0.0, n - 1)
        base = np.minimum(np.floor(cell).astype(np.int64), n - 2)
        t = cell - base
        out = np.zeros((positions.shape[0], 3))
        for corner in itertools.product((0, 1), repeat=3):
            weight = np.prod(np.where(np.array(corner) == 1, t, 1.0 - t), axis=1)
            i, j, k = (base + np.array(corner)).T
            out += weight[:, None] * self.values[i, j, k]
        return out

    @cached_property
    def max_speed(self) -> float:
        """The largest node speed (m/s), exact: trilinear values are convex combinations
        of the nodes'."""
        return float(np.max(np.linalg.norm(self.values, axis=-1)))


def body_to_ned(attitudes: np.ndarray) -> np.ndarray:
    """Fossen's ZYX body-to-NED rotations ``J1`` (eq. 4) for (N, 3) attitudes
    ``[phi, theta, psi]`` (rad): (N, 3, 3)."""
    angles = np.asarray(attitudes, dtype=float).T
    (cf, ct, cp), (sf, st, sp) = np.cos(angles), np.sin(angles)
    rows = [[cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
            [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
            [-st, ct * sf, ct * cf]]
    return np.moveaxis(np.array(rows), -1, 0)


def relative_velocity(states: np.ndarray, current: CurrentField) -> np.ndarray:
    """Body-frame linear velocity through the water (m/s).

    Parameters
    ----------
    states : vehicle states (N, 12) or one state (12,) in the layout of
        :mod:`rksp.dynamics.state`.
    current : the water's velocity field.

    Returns
    -------
    ``nu[0:3] - J1(phi, theta, psi)^T v_c(position)``: (N, 3), or (3,) for one state.
    """
    array = np.asarray(states, dtype=float)
    single = array.ndim == 1
    batch = array.reshape(1, NX) if single else array
    if batch.ndim != 2 or batch.shape[1] != NX:
        raise ValueError(f"states must be (N, {NX}) or ({NX},), got shape {array.shape}")
    water = current.at(batch[:, POSITION])
    rotation = body_to_ned(batch[:, ATTITUDE])
    relative = batch[:, VELOCITY] - np.einsum("nji,nj->ni", rotation, water)
    return relative[0] if single else relative
