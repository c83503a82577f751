"""What stages hand on: trajectories, waypoints, path figures; and their JSON form.

:func:`json_value` is the one place where a result or its figures become
JSON: dataclasses become objects (fields in order), enums their values,
numpy values plain numbers and lists, a non-finite number null (JSON has
no inf: ``min_clearance_m`` with no obstacle in reach is null), a trajectory the shared format's
samples and waypoints their objects; a field whose metadata says
``json=False`` (a plot's tree, a simulator state) is left out.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Trajectory:
    """Time-stamped states and controls; ``controls[k]`` is held over
    ``[t[k], t[k+1])`` (zero-order hold), the last one after the end.  The states'
    velocity is over ground (body frame); ``velocity_water`` the body-frame velocity
    through the water where a current flows (None: still water, the same).  The
    shared format's samples (:meth:`to_samples`) are its JSON form."""

    t: np.ndarray          # (N,) s
    states: np.ndarray     # (N, 12)
    controls: np.ndarray   # (N, 3) rudder rad, elevator rad, thrust N
    velocity_water: np.ndarray | None = None   # (N, 3) m/s, body frame

    @property
    def water_velocity(self) -> np.ndarray:
        """(N, 3) m/s body-frame velocity through the water."""
        return self.states[:, 6:9] if self.velocity_water is None else self.velocity_water

    @property
    def duration(self) -> float:
        """Seconds from the first to the last sample."""
        return float(self.t[-1] - self.t[0])

    @property
    def length(self) -> float:
        """Path length (m) of the polyline through the samples."""
        return float(np.linalg.norm(np.diff(self.states[:, :3], axis=0), axis=1).sum())

    def to_samples(self) -> list[dict[str, Any]]:
        """The trajectory as samples of the shared format (each block of columns
        converted once, not per sample: this is on the re-plan's answer path)."""
        t = np.round(self.t, 6).tolist()
        s = self.states
        position, attitude = s[:, 0:3].tolist(), s[:, 3:6].tolist()
        velocity, rates = s[:, 6:9].tolist(), s[:, 9:12].tolist()
        water, controls = self.water_velocity.tolist(), self.controls.tolist()
        return [{"t": t[k], "position": position[k], "attitude": attitude[k],
                 "velocity": velocity[k], "velocity_water": water[k], "rates": rates[k],
                 "controls": {"rudder": controls[k][0], "elevator": controls[k][1],
                              "thrust": controls[k][2]}}
                for k in range(len(t))]


def concatenate(pieces: list[tuple[np.ndarray, np.ndarray]], dt: float) -> Trajectory:
    """Join consecutive edges ``(states (n+1, 12), controls (n, 3))`` that share
    their end and start states into one trajectory with step ``dt`` (s)."""
    states = [pieces[0][0][:1]] + [s[1:] for s, _ in pieces]
    controls = [c for _, c in pieces]
    all_states = np.vstack(states)
    all_controls = np.vstack([*controls, controls[-1][-1:]])
    return Trajectory(dt * np.arange(len(all_states)), all_states, all_controls)


@dataclass(frozen=True)
class Waypoints:
    """Tree vertices along the path: positions (K, 3) m, headings (K,) rad, times (K,) s;
    ``closed_loop`` (K, 19) the simulator states there, when known (not serialised)."""

    positions: np.ndarray
    headings: np.ndarray
    times: np.ndarray
    closed_loop: np.ndarray | None = None

    def to_list(self) -> list[dict[str, Any]]:
        """Waypoints as JSON objects."""
        return [{"position": p.tolist(), "yaw": float(h), "t": round(float(t), 6)}
                for p, h, t in zip(self.positions, self.headings, self.times, strict=True)]


@dataclass(frozen=True)
class PathFigures:
    """Duration (s), length (m) and, where they are known, waypoint count, energy (J)
    and mean speed over ground (m/s) of a path."""

    duration_s: float
    length_m: float
    waypoints: int | None = None
    energy_j: float | None = None
    mean_speed_mps: float | None = None

    @classmethod
    def of(cls, trajectory: Trajectory, waypoints: int | None = None) -> PathFigures:
        """The figures of ``trajectory`` (rounded to mm and ms)."""
        return cls(round(trajectory.duration, 3), round(trajectory.length, 3), waypoints)


def json_value(value: Any) -> Any:
    """``value`` as plain JSON data (see the module docstring)."""
    if isinstance(value, Trajectory):
        return value.to_samples()
    if isinstance(value, Waypoints):
        return value.to_list()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: json_value(getattr(value, f.name)) for f in dataclasses.fields(value)
                if f.metadata.get("json", True)}
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, np.ndarray):
        return json_value(value.tolist()) if value.dtype.kind == "f" else value.tolist()
    if isinstance(value, np.generic):
        return json_value(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): json_value(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_value(v) for v in value]
    return value
