"""The world a simulated mission flies in, and what the sonar tells the planner of it.

The truth: every static obstacle (known and hidden) where it is, and each moving
obstacle on its :class:`TrueTrack`, straight unless a :class:`VelocityChange`
turns it some time after the sonar first sees it (then piecewise linear).  The
reports: :class:`World` reveals what the sonar (:mod:`rksp.mission.sonar`) sees
of the truth and reports the moving obstacles seen so far, each where it is at
report time plus, with :attr:`Disturbances.report_noise_m`, seeded Gaussian
position noise (independent per axis), at its true velocity of the moment.
:class:`Disturbances` also carries the plant's model mismatch (its drag factor,
applied by :func:`plant_vehicle`); its default disturbs nothing.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rksp.dynamics.parameters import ParameterError, VehicleParameters
from rksp.mission.sonar import sensed
from rksp.planner.core.flyability import Check, FlyabilityReport, check_flyable
from rksp.planner.core.problem import PlanningProblem
from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import MovingObstacle, space_time_gaps
from rksp.planner.lrk.update import ObstacleUpdate

#: s between re-plans while a moving obstacle is in view
MOVING_UPDATE_PERIOD = 10.0
#: quadratic damping coefficients the plant's drag factor scales (surge, sway, heave)
DRAG_COEFFICIENTS = ("Xuu", "Yvv", "Zww")


def _finite(name: str, value: object) -> float:
    """``value`` as a finite float, else ``ValueError`` naming the field."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{name}: must be a number, got {type(value).__name__}")
    if not math.isfinite(value):
        raise ValueError(f"{name}: must be finite, got {value}")
    return float(value)


@dataclass(frozen=True)
class VelocityChange:
    """A moving obstacle that turns or changes speed: obstacle ``obstacle_id`` takes the
    velocity ``velocity_m_s`` (NED, m/s) ``delay_s`` seconds after the sonar first
    sees it (immediately for 0)."""

    obstacle_id: str
    delay_s: float
    velocity_m_s: tuple[float, float, float]

    def __post_init__(self) -> None:
        if not isinstance(self.obstacle_id, str) or not self.obstacle_id:
            raise ValueError("velocity_change.obstacle_id: must be a non-empty string")
        if _finite("velocity_change.delay_s", self.delay_s) < 0.0:
            raise ValueError(f"velocity_change.delay_s: must be >= 0, got {self.delay_s}")
        velocity = tuple(self.velocity_m_s)
        if len(velocity) != 3:
            raise ValueError("velocity_change.velocity_m_s: must be 3 numbers (m/s)")
        # stored as floats, hashable (a list given is kept as a tuple)
        object.__setattr__(self, "delay_s", float(self.delay_s))
        object.__setattr__(self, "velocity_m_s", tuple(
            _finite(f"velocity_change.velocity_m_s[{i}]", v) for i, v in enumerate(velocity)))


@dataclass(frozen=True)
class Disturbances:
    """What a simulated mission is disturbed by; the default disturbs nothing.

    Parameters
    ----------
    report_noise_m : standard deviation (m) of the Gaussian noise on each moving
        obstacle's reported position, per axis; 0 for exact reports.
    velocity_change : a moving obstacle's change of velocity after its first
        sighting, or None.
    plant_drag_factor : the simulated vehicle's surge, sway and heave quadratic
        damping (``Xuu``, ``Yvv``, ``Zww``) over the planner's (1.1: 10 % more drag).
    seed : seed of the report noise.

    Raises
    ------
    ValueError
        A field out of its range, named in the message (``report_noise_m: ...``).
    """

    report_noise_m: float = 0.0
    velocity_change: VelocityChange | None = None
    plant_drag_factor: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        if _finite("report_noise_m", self.report_noise_m) < 0.0:
            raise ValueError(f"report_noise_m: must be >= 0, got {self.report_noise_m}")
        if _finite("plant_drag_factor", self.plant_drag_factor) <= 0.0:
            raise ValueError(f"plant_drag_factor: must be positive, got "
                             f"{self.plant_drag_factor}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed: must be an integer >= 0, got {self.seed!r}")
        if self.velocity_change is not None and not isinstance(self.velocity_change,
                                                               VelocityChange):
            raise ValueError("velocity_change: must be a VelocityChange or None, got "
                             f"{type(self.velocity_change).__name__}")


def plant_vehicle(vehicle: VehicleParameters, drag_factor: float) -> VehicleParameters:
    """``vehicle`` with its quadratic damping ``DRAG_COEFFICIENTS`` times ``drag_factor``;
    ``ValueError`` naming ``plant_drag_factor`` when the result is no valid vehicle
    (e.g. too much drag to reach the cruise speed)."""
    if drag_factor == 1.0:
        return vehicle
    try:
        return vehicle.with_overrides({name: drag_factor * getattr(vehicle, name)
                                       for name in DRAG_COEFFICIENTS})
    except ParameterError as err:
        raise ValueError(f"plant_drag_factor: {drag_factor:g} gives no valid vehicle"
                         f" ({err})") from None


class TrueTrack:
    """Where a moving obstacle really is: piecewise linear in time, one
    :class:`MovingObstacle` (its shape at the piece's start and the piece's velocity)
    per piece, each piece from its start time (s) to the next one's."""

    def __init__(self, obstacle: Obstacle) -> None:
        self.id = obstacle.id
        self.starts: list[float] = [-math.inf]
        self.pieces: list[MovingObstacle] = [MovingObstacle(obstacle, 0.0)]

    def _piece(self, t: float) -> MovingObstacle:
        return self.pieces[int(np.searchsorted(self.starts, t, side="right")) - 1]

    def at(self, t: float) -> Obstacle:
        """The obstacle at time ``t`` (s), with the velocity it has then."""
        return self._piece(t).at(t, growth=0.0)

    def change_velocity(self, t: float, velocity: np.ndarray) -> None:
        """From ``t`` (s, after every piece's start) on, the obstacle moves at
        ``velocity`` (m/s)."""
        if t <= self.starts[-1]:
            raise ValueError(f"a track's pieces start in order: {t} after {self.starts[-1]}")
        ob = dataclasses.replace(self.at(t), velocity=np.asarray(velocity, dtype=float))
        self.starts.append(float(t))
        self.pieces.append(MovingObstacle(ob, float(t)))

    def gaps(self, t: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """Distance (m) from each position (N, 3) at its time (N,) s to the obstacle there."""
        out = np.full(len(t), np.inf)
        ends = [*self.starts[1:], math.inf]
        for start, end, piece in zip(self.starts, ends, self.pieces, strict=True):
            inside = (t >= start) & (t < end)
            if inside.any():
                out[inside] = space_time_gaps(t[inside], positions[inside], piece, growth=0.0)
        return out


class World:
    """The truth of one mission, what its sonar has seen so far and when it last
    reported moving obstacles; the reports of a re-plan (:meth:`update`)."""

    def __init__(self, problem: PlanningProblem, disturbances: Disturbances | None = None
                 ) -> None:
        sc = problem.scenario
        self.scenario = sc
        self.disturbances = disturbances or Disturbances()
        self.unknown = {ob.id: ob for ob in sc.unknown_obstacles}
        self.tracks = {ob.id: TrueTrack(ob) for ob in sc.moving_obstacles}
        change = self.disturbances.velocity_change
        if change is not None and change.obstacle_id not in self.tracks:
            raise ValueError(f"velocity_change.obstacle_id: no moving obstacle"
                             f" {change.obstacle_id!r} in scenario {sc.name!r}")
        self.revealed: dict[str, Obstacle] = {}
        self.first_seen: dict[str, float] = {}     # insertion-ordered: first sighting (s)
        self.last_moving_update = -math.inf
        self._rng = np.random.default_rng(self.disturbances.seed)

    def ping(self, t: float, x: np.ndarray) -> tuple[str | None, bool]:
        """A ping at time ``t`` (s) from state ``x``: what it found worth a re-plan (or
        None), and whether a moving obstacle is in view.  A moving obstacle's first
        sighting schedules its velocity change, if it has one."""
        sc, trigger = self.scenario, None
        for ident, ob in self.unknown.items():
            if ident not in self.revealed and sensed(ob, x[:3], x[5], sc.sensor_range,
                                                     sc.sensor_fov):
                self.revealed[ident] = ob
                trigger = f"unknown obstacle {ident} detected"
        in_view = [i for i, track in self.tracks.items()
                   if sensed(track.at(t), x[:3], x[5], sc.sensor_range, sc.sensor_fov)]
        new_moving = [i for i in in_view if i not in self.first_seen]
        if new_moving:
            trigger = trigger or f"moving obstacle {new_moving[0]} detected"
        elif in_view and t - self.last_moving_update >= MOVING_UPDATE_PERIOD:
            trigger = trigger or f"moving obstacle {in_view[0]} update"
        change = self.disturbances.velocity_change
        for ident in new_moving:
            self.first_seen[ident] = t
            if change is not None and change.obstacle_id == ident:
                self.tracks[ident].change_velocity(t + change.delay_s,
                                                   np.asarray(change.velocity_m_s))
        return trigger, bool(in_view)

    def update(self, t: float) -> ObstacleUpdate:
        """The obstacle update of a re-plan at ``t`` (s): every revealed static obstacle,
        and every moving one seen so far where it is now (plus the report noise) with
        its velocity of the moment."""
        noise = self.disturbances.report_noise_m
        reports = []
        for ident in self.first_seen:
            ob = self.tracks[ident].at(t)
            if noise > 0.0:
                ob = dataclasses.replace(ob, center=ob.center + self._rng.normal(0.0, noise, 3))
            reports.append(MovingObstacle(ob, t))
        return ObstacleUpdate(static=tuple(self.revealed.values()), moving=tuple(reports))



def _moving_clearance(t: np.ndarray, positions: np.ndarray, tracks: Sequence[TrueTrack],
                      clearance: float) -> Check:
    """The ``moving_clearance`` check of a flight against the true tracks (m)."""
    gaps = np.min([track.gaps(t, positions) for track in tracks]
                  or [np.full(len(t), np.inf)], axis=0)
    bad = np.nonzero(~(gaps >= clearance))[0]
    least = float(gaps.min())
    first = int(bad[0]) if bad.size else None
    return Check("moving_clearance", not bad.size, least if math.isfinite(least) else None,
                 clearance, clearance, "m", ">=", first,
                 None if first is None else float(t[first]))


def executed_flyability(problem: PlanningProblem, t: np.ndarray, states: np.ndarray,
                        applied: np.ndarray, *, tracks: Sequence[TrueTrack] | None = None,
                        vehicle: VehicleParameters | None = None) -> FlyabilityReport | None:
    """The flyability check of an executed flight against the truth; None for fewer
    than two samples.

    Parameters
    ----------
    problem : the mission (bounds, clearance (m), limits, every static obstacle, known
        and hidden, where it is).
    t, states, applied : the flight: times (N,) s, states (N, 12), the controls
        (N-1, 3) applied over each step (the last one held at the end).
    tracks : the moving obstacles' true tracks; default each scenario obstacle's
        straight track.
    vehicle : the plant's model, for the dynamic consistency and the trim before the
        first step; default the problem's.
    """
    if len(t) < 2:
        return None
    sc = problem.scenario
    truth = problem if vehicle is None else dataclasses.replace(problem, vehicle=vehicle)
    if tracks is None:
        tracks = [TrueTrack(ob) for ob in sc.moving_obstacles]
    flight = Trajectory(t, states, np.vstack([applied, applied[-1:]]))
    report = check_flyable(flight, truth, static=[*sc.obstacles, *sc.unknown_obstacles],
                           growth=0.0)
    moving = _moving_clearance(t, states[:, :3], tracks, sc.clearance)
    checks = tuple(moving if c.name == moving.name else c for c in report.checks)
    failures = [c.summary for c in checks if c.summary]
    return FlyabilityReport(not failures, "; ".join(failures) or None, checks)
