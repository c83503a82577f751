"""What a plan optimises: the request's ``objective``, ``speed`` and ``arrive_by_s``.

- ``cruise`` (the default): fly at the requested speed through the water
  (default the vehicle's cruise speed) and minimise time at that speed,
  i.e. the shortest flyable path; the thruster does what holding the speed
  takes.
- ``min_time``: minimise the arrival time, the speed through the water
  capped at ``speed`` when one is given.
- ``min_energy``: minimise the energy the vehicle uses, propulsive (thrust
  times speed through the water, integrated) plus the hotel load
  (``vehicle.hotel_power`` W times the duration, so that crawling is not
  free), arriving by ``arrive_by_s`` when one is given.

Every stage flies the objective's :attr:`Objective.planning_speed`: RKP's
steer, the waypoint follower, LRK's sections and the tracker's linearisation
(the problem's vehicle carries it as its ``cruise_speed``), so that sections
join the rest of a plan at the same speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from rksp.dynamics.parameters import VehicleParameters
from rksp.planner.core.outcome import PlanStatus, Rejection

#: the cruise band the OCP holds the speed through the water in (fraction of the speed)
CRUISE_BAND = 0.01
#: s, time constant of the start transient the speed band allows from the start speed:
#: the band is widened by the start's excess times ``(1 + t / tau) exp(-t / tau)``
#: (flat at the start, where the thrust ramps, then closing on the band)
SPEED_TRANSIENT_S = 4.0
#: s after which the transient's widening is below 0.5 % of the start's excess
SETTLED_AFTER_S = 7.5 * SPEED_TRANSIENT_S


class ObjectiveKind(StrEnum):
    """The objectives a request may ask for."""

    CRUISE = "cruise"
    MIN_TIME = "min_time"
    MIN_ENERGY = "min_energy"


@dataclass(frozen=True)
class Objective:
    """A request's objective: ``kind``, ``speed`` (m/s through the water: the cruise
    speed of ``cruise``, the cap of ``min_time``; None for the vehicle's cruise speed,
    or no cap) and ``arrive_by_s`` (s, ``min_energy`` only; None for no deadline)."""

    kind: ObjectiveKind = ObjectiveKind.CRUISE
    speed: float | None = None
    arrive_by_s: float | None = None

    def planning_speed(self, vehicle: VehicleParameters) -> float:
        """m/s through the water RKP, the follower and LRK fly: the requested speed,
        else the vehicle's cruise speed (a ``min_time`` cap below it: the cap)."""
        if self.speed is None:
            return vehicle.cruise_speed
        if self.kind is ObjectiveKind.MIN_TIME:
            return min(self.speed, vehicle.cruise_speed)
        return self.speed

    def speed_band(self, vehicle: VehicleParameters) -> tuple[float, float]:
        """The band (m/s) the OCP holds the speed through the water in after the start
        transient: ``cruise`` within :data:`CRUISE_BAND` of its speed, ``min_time`` below
        its cap, ``min_energy`` unbounded (the vehicle's own limits)."""
        if self.kind is ObjectiveKind.CRUISE:
            s = self.planning_speed(vehicle)
            return s * (1.0 - CRUISE_BAND), s * (1.0 + CRUISE_BAND)
        if self.kind is ObjectiveKind.MIN_TIME and self.speed is not None:
            return -math.inf, self.speed
        return -math.inf, math.inf

    @property
    def minimises_energy(self) -> bool:
        """True for ``min_energy``: the OCP's cost is energy rather than time."""
        return self.kind is ObjectiveKind.MIN_ENERGY


def parse_objective(kind: str | None = None, speed: float | None = None,
                    arrive_by_s: float | None = None) -> Objective | Rejection:
    """The request's options as an :class:`Objective`, or a rejection naming the field.

    ``speed`` and ``arrive_by_s`` must be positive and finite; ``arrive_by_s`` only
    goes with ``min_energy``.  The vehicle-dependent checks (a speed the vehicle can
    reach, a deadline it can meet) are :func:`objective_problem`'s.
    """
    try:
        chosen = ObjectiveKind(kind) if kind is not None else ObjectiveKind.CRUISE
    except ValueError:
        names = ", ".join(k.value for k in ObjectiveKind)
        return Rejection(f"must be one of {names}, got {kind!r}", PlanStatus.INVALID_PROBLEM,
                         "objective")
    for name, value in (("speed", speed), ("arrive_by_s", arrive_by_s)):
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value) or value <= 0.0:
            return Rejection(f"must be a positive finite number, got {value!r}",
                             PlanStatus.INVALID_PROBLEM, name)
    if arrive_by_s is not None and chosen is not ObjectiveKind.MIN_ENERGY:
        return Rejection(f"only applies to min_energy, not {chosen.value}",
                         PlanStatus.INVALID_PROBLEM, "arrive_by_s")
    return Objective(chosen, None if speed is None else float(speed),
                     None if arrive_by_s is None else float(arrive_by_s))


def objective_problem(objective: Objective, vehicle: VehicleParameters,
                      distance: float) -> Rejection | None:
    """Why ``objective`` cannot be flown by ``vehicle`` over a goal ``distance`` m away
    (straight line), or None: a speed at or beyond the vehicle's top speed, or a deadline
    sooner than the straight line at top speed."""
    if objective.speed is not None and objective.speed >= vehicle.max_speed:
        return Rejection(f"{objective.speed:g} m/s is beyond reach: the vehicle's top speed"
                         f" through the water is {vehicle.max_speed:.4g} m/s",
                         PlanStatus.INVALID_PROBLEM, "speed")
    if objective.arrive_by_s is not None:
        soonest = distance / vehicle.max_speed
        if objective.arrive_by_s < soonest:
            return Rejection(f"{objective.arrive_by_s:g} s is too soon: the goal is"
                             f" {distance:.1f} m away, at least {soonest:.1f} s at the top"
                             f" speed {vehicle.max_speed:.4g} m/s", PlanStatus.INVALID_PROBLEM,
                             "arrive_by_s")
    return None
