"""Planner output: trajectory, waypoints, statistics, in the shared JSON format."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from rksp.planner.core.outcome import PlanStatus


@dataclass(frozen=True)
class Trajectory:
    """Time-stamped states and controls; ``controls[k]`` is held over
    ``[t[k], t[k+1])`` (zero-order hold), the last one after the end."""

    t: np.ndarray          # (N,) s
    states: np.ndarray     # (N, 12)
    controls: np.ndarray   # (N, 3) rudder rad, elevator rad, thrust N

    @property
    def duration(self) -> float:
        """Seconds from the first to the last sample."""
        return float(self.t[-1] - self.t[0])

    @property
    def length(self) -> float:
        """Path length (m) of the polyline through the samples."""
        return float(np.linalg.norm(np.diff(self.states[:, :3], axis=0), axis=1).sum())

    def to_samples(self) -> list[dict[str, Any]]:
        """The trajectory as samples of the shared format."""
        rows = []
        for k in range(len(self.t)):
            s, c = self.states[k], self.controls[k]
            rows.append({
                "t": round(float(self.t[k]), 6),
                "position": s[0:3].tolist(), "attitude": s[3:6].tolist(),
                "velocity": s[6:9].tolist(), "rates": s[9:12].tolist(),
                "controls": {"rudder": float(c[0]), "elevator": float(c[1]),
                             "thrust": float(c[2])},
            })
        return rows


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
class PlanResult:
    """The outcome of a planning call.  ``trajectory`` is present for EXACT and
    APPROXIMATE; ``tree_edges`` holds the tree's branches (positions) for plots."""

    status: PlanStatus
    message: str
    trajectory: Trajectory | None = None
    waypoints: Waypoints | None = None
    stats: dict[str, Any] = field(default_factory=dict)
    tree_edges: tuple[np.ndarray, ...] = ()

    def to_json(self) -> dict[str, Any]:
        """``{"status", "message", "trajectory", "waypoints", "stats"}``."""
        return {
            "status": self.status.value,
            "message": self.message,
            "trajectory": self.trajectory.to_samples() if self.trajectory else [],
            "waypoints": self.waypoints.to_list() if self.waypoints else [],
            "stats": self.stats,
        }
