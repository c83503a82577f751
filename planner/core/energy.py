"""Energy, speed and arrival figures of a trajectory, and its velocity through the water.

The propulsive energy is the thrust times the surge speed through the water,
integrated over the flight: the thrust ``F_k`` is held over ``[t_k, t_k+1)``
(the trajectory's zero-order hold) and the surge through the water is taken
as the mean of the interval's ends,

    E_prop = sum_k F_k (u_r,k + u_r,k+1) / 2 (t_k+1 - t_k),

the mechanical power the propeller delivers to the water (no propulsive
efficiency is modelled).  The hotel load adds ``P_hotel (t_N - t_0)``.  The
mean speed is over ground (path length over duration); the mean speed
through the water is the time average of the surge through the water.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from rksp.dynamics.current import CurrentField, relative_velocity
from rksp.dynamics.state import THRUST
from rksp.planner.core.trajectory import Trajectory


@dataclass(frozen=True)
class EnergyFigures:
    """Energy (J: total, propulsive, hotel), mean speeds (m/s: over ground, surge
    through the water) and the arrival time ``eta_s`` (s, the last sample's time)."""

    energy_j: float
    propulsive_energy_j: float
    hotel_energy_j: float
    mean_speed_mps: float
    mean_water_speed_mps: float
    eta_s: float


def in_water(trajectory: Trajectory, current: CurrentField) -> Trajectory:
    """``trajectory`` with its body-frame velocity through the water (``velocity_water``)
    computed in ``current`` (None in still water, where it equals the velocity)."""
    if current.is_still:
        if trajectory.velocity_water is None:
            return trajectory
        return dataclasses.replace(trajectory, velocity_water=None)
    return dataclasses.replace(trajectory,
                               velocity_water=relative_velocity(trajectory.states, current))


def energy_figures(trajectory: Trajectory, hotel_w: float,
                   current: CurrentField) -> EnergyFigures:
    """The figures of the module docstring for ``trajectory`` flown in ``current`` with a
    hotel load of ``hotel_w`` W (rounded: J to 0.1, m/s to 1e-4, s to ms)."""
    surge = in_water(trajectory, current).water_velocity[:, 0]
    dt = np.diff(trajectory.t)
    thrust = trajectory.controls[:-1, THRUST]
    propulsive = float(np.sum(thrust * 0.5 * (surge[:-1] + surge[1:]) * dt))
    duration = trajectory.duration
    hotel = hotel_w * duration
    mean_water = float(np.sum(0.5 * (surge[:-1] + surge[1:]) * dt) / duration) if duration else 0.0
    mean_ground = trajectory.length / duration if duration else 0.0
    return EnergyFigures(round(propulsive + hotel, 1), round(propulsive, 1), round(hotel, 1),
                         round(mean_ground, 4), round(mean_water, 4),
                         round(float(trajectory.t[-1]), 3))
