"""Dynamics demo: a turning circle and a depth change under the autopilot.

``rksp demo`` runs it on the embedded default vehicle, prints the figures
and writes a PNG plot (top view, depth profile, fins and thrust).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rksp.dynamics.maneuvers import autopilot_turn, depth_step, full_rudder_turn
from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.dynamics.state import THETA, Z


@dataclass(frozen=True)
class DemoFigures:
    """What the demo measured, SI units."""

    autopilot_turn_radius: float
    autopilot_turn_rate: float
    full_rudder_turn_radius: float
    full_rudder_turn_speed: float
    depth_step_overshoot: float
    depth_step_settling_time: float
    depth_step_max_pitch: float
    depth_step_max_pitch_rate: float
    wall_time: float

    def lines(self) -> list[str]:
        """Human-readable figures, one per line."""
        return [
            "turning circle under autopilot (3 deg/s limit, 0.15 deg/s margin): radius"
            f" {self.autopilot_turn_radius:.2f} m,"
            f" yaw rate {np.degrees(self.autopilot_turn_rate):.3f} deg/s",
            f"turning circle at full rudder (15 deg, open loop): radius"
            f" {self.full_rudder_turn_radius:.2f} m at {self.full_rudder_turn_speed:.3f} m/s",
            f"depth step 30 -> 50 m: overshoot {100 * self.depth_step_overshoot:.2f} %,"
            f" settles (2 %) in {self.depth_step_settling_time:.1f} s, max pitch"
            f" {np.degrees(self.depth_step_max_pitch):.2f} deg, max pitch rate"
            f" {np.degrees(self.depth_step_max_pitch_rate):.3f} deg/s",
            f"simulated in {self.wall_time:.2f} s wall time",
        ]


def run_demo(plot_path: Path | None) -> DemoFigures:
    """Fly the demo manoeuvres; write the plot to ``plot_path`` when given."""
    started = time.perf_counter()
    sim = ClosedLoopSimulator()
    turn = autopilot_turn(sim)
    rudder = full_rudder_turn(sim)
    step = depth_step(sim)
    figures = DemoFigures(
        turn.radius, turn.yaw_rate, rudder.radius, rudder.speed, step.overshoot,
        step.settling_time, step.max_pitch, step.max_pitch_rate,
        time.perf_counter() - started,
    )
    if plot_path is not None:
        _plot(plot_path, turn.states, rudder.states, step.rollout.t, step.rollout.states,
              step.rollout.controls)
    return figures


def _plot(path: Path, turn: np.ndarray, rudder: np.ndarray, t: np.ndarray,
          states: np.ndarray, controls: np.ndarray) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    top = axes[0]
    top.plot(turn[:, 1], turn[:, 0], label="autopilot, 3 deg/s")
    top.plot(rudder[:, 1], rudder[:, 0], label="full rudder, open loop")
    top.set_xlabel("east y (m)")
    top.set_ylabel("north x (m)")
    top.set_aspect("equal")
    top.set_title("turning circles (top view)")
    top.legend()
    depth = axes[1]
    depth.plot(t, states[:, Z], label="depth (m)")
    depth.invert_yaxis()
    depth.set_xlabel("t (s)")
    depth.set_ylabel("depth z (m)")
    pitch = depth.twinx()
    pitch.plot(t, np.degrees(states[:, THETA]), color="tab:red", label="pitch (deg)")
    pitch.set_ylabel("pitch (deg)")
    depth.set_title("depth step 30 -> 50 m")
    ctl = axes[2]
    ctl.plot(t[:-1], np.degrees(controls[:, 1]), label="elevator (deg)")
    ctl.plot(t[:-1], controls[:, 2], label="thrust (N)")
    ctl.set_xlabel("t (s)")
    ctl.set_title("controls during the depth step")
    ctl.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
