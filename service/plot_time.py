"""Panels over time: attitude, Euler rates, actuators and their rates, with their limits;
and, for missions, the sonar's view.

Every limit is the vehicle's (:class:`~rksp.dynamics.parameters.VehicleParameters`,
the scenario's overrides applied), drawn as dashed red lines: pitch
``pitch_cmd_max``, the Euler pitch and yaw rates (eq. 5 of the seed;
:func:`rksp.dynamics.model.euler_rates`) ``pitch_rate_max`` and
``yaw_rate_max``, fins ``fin_max`` and slew ``fin_rate_max``, thrust
``thrust_min``-``thrust_max`` and slew :func:`~rksp.dynamics.actuators.thrust_rate_max`.
Controls are held from each sample to the next (drawn as steps); an actuator's
rate is the change between two held values over the step.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rksp.dynamics.actuators import thrust_rate_max
from rksp.dynamics.model import euler_rates
from rksp.service.plot_input import PlotInput
from rksp.service.plot_sonar import Detection, ranges

LIMIT = {"color": "#b2182b", "ls": "--", "lw": 1.3}
DEG = math.degrees(1.0)


def _limits(ax: Any, low: float, high: float, text: str) -> None:
    ax.axhline(high, **LIMIT, label=text)
    ax.axhline(low, **LIMIT)


def _finish(ax: Any, title: str, ylabel: str, t_end: float) -> None:
    ax.set_title(title)
    ax.set_ylabel(ylabel)
    ax.set_xlabel("t (s)")
    ax.set_xlim(0.0, max(t_end, 1.0))
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8.5, ncol=3, framealpha=0.85)


def _rates(t: np.ndarray, controls: np.ndarray) -> np.ndarray:
    """Rate of each held control (n, 3) over each step (the last one repeated)."""
    if len(t) < 2:
        return np.zeros_like(controls)
    rates = np.diff(controls, axis=0) / np.diff(t)[:, None]
    return np.vstack([rates, rates[-1:]])


def pitch_panel(ax: Any, inp: PlotInput) -> None:
    """Pitch and roll (deg) with the pitch limit."""
    p = inp.vehicle
    ax.plot(inp.t, inp.states[:, 4] * DEG, color="#1f5fbf", lw=1.4, label="pitch")
    ax.plot(inp.t, inp.states[:, 3] * DEG, color="0.45", lw=0.7, alpha=0.8, label="roll")
    limit = p.pitch_cmd_max * DEG
    _limits(ax, -limit, limit, f"limit ±{limit:.0f}°")
    ax.set_ylim(-1.35 * limit, 1.35 * limit)
    _finish(ax, "attitude", "angle (deg)", float(inp.t[-1]))


def euler_rate_panel(ax: Any, inp: PlotInput) -> None:
    """Euler pitch and yaw rates (deg/s) with their limits."""
    p, s = inp.vehicle, inp.states
    theta_rate, psi_rate = euler_rates(s[:, 3], s[:, 4], s[:, 10], s[:, 11])
    ax.plot(inp.t, theta_rate * DEG, color="#1f5fbf", lw=1.2, label="pitch rate")
    ax.plot(inp.t, psi_rate * DEG, color="#e66100", lw=1.2, label="yaw rate")
    pitch_limit, yaw_limit = p.pitch_rate_max * DEG, p.yaw_rate_max * DEG
    if math.isclose(pitch_limit, yaw_limit):
        _limits(ax, -pitch_limit, pitch_limit, f"limit ±{pitch_limit:g} deg/s")
    else:
        _limits(ax, -pitch_limit, pitch_limit, f"pitch rate limit ±{pitch_limit:g} deg/s")
        ax.axhline(yaw_limit, **{**LIMIT, "ls": ":"}, label=f"yaw rate limit ±{yaw_limit:g}")
        ax.axhline(-yaw_limit, **{**LIMIT, "ls": ":"})
    top = max(pitch_limit, yaw_limit)
    ax.set_ylim(-1.4 * top, 1.4 * top)
    _finish(ax, "Euler rates", "rate (deg/s)", float(inp.t[-1]))


def fin_panel(ax: Any, inp: PlotInput) -> None:
    """Rudder and elevator (deg) with the fin limit."""
    limit = inp.vehicle.fin_max * DEG
    ax.step(inp.t, inp.controls[:, 0] * DEG, where="post", color="#1b9e77", lw=1.1,
            label="rudder")
    ax.step(inp.t, inp.controls[:, 1] * DEG, where="post", color="#7570b3", lw=1.1,
            label="elevator")
    _limits(ax, -limit, limit, f"limit ±{limit:.0f}°")
    ax.set_ylim(-1.35 * limit, 1.35 * limit)
    _finish(ax, "fins", "deflection (deg)", float(inp.t[-1]))


def fin_rate_panel(ax: Any, inp: PlotInput) -> None:
    """Rudder and elevator rates (deg/s) with the slew limit."""
    rates = _rates(inp.t, inp.controls)
    limit = inp.vehicle.fin_rate_max * DEG
    ax.step(inp.t, rates[:, 0] * DEG, where="post", color="#1b9e77", lw=1.0,
            label="rudder rate")
    ax.step(inp.t, rates[:, 1] * DEG, where="post", color="#7570b3", lw=1.0,
            label="elevator rate")
    _limits(ax, -limit, limit, f"slew limit ±{limit:.0f} deg/s")
    ax.set_ylim(-1.35 * limit, 1.35 * limit)
    _finish(ax, "fin rates", "rate (deg/s)", float(inp.t[-1]))


def thrust_panel(ax: Any, inp: PlotInput) -> None:
    """Thrust (N) with its range."""
    p = inp.vehicle
    ax.step(inp.t, inp.controls[:, 2], where="post", color="#d95f02", lw=1.2, label="thrust")
    _limits(ax, p.thrust_min, p.thrust_max, f"range {p.thrust_min:g}-{p.thrust_max:g} N")
    span = p.thrust_max - p.thrust_min
    ax.set_ylim(p.thrust_min - 0.1 * span, p.thrust_max + 0.3 * span)
    _finish(ax, "thrust", "thrust (N)", float(inp.t[-1]))


def thrust_rate_panel(ax: Any, inp: PlotInput) -> None:
    """Thrust rate (N/s) with the slew limit."""
    limit = thrust_rate_max(inp.vehicle)
    ax.step(inp.t, _rates(inp.t, inp.controls)[:, 2], where="post", color="#d95f02", lw=1.0,
            label="thrust rate")
    _limits(ax, -limit, limit, f"slew limit ±{limit:g} N/s")
    ax.set_ylim(-1.35 * limit, 1.35 * limit)
    _finish(ax, "thrust rate", "rate (N/s)", float(inp.t[-1]))


def sonar_panel(ax: Any, inp: PlotInput, found: list[Detection]) -> None:
    """Range to each hidden and moving obstacle over time, the sonar's range, the first
    detections and the re-plans."""
    sc = inp.scenario
    every = max(1, len(inp.t) // 3000)
    times = inp.t[::every]
    colours = iter(["#e69f00", "#cc79a7", "#56b4e9", "#009e73", "#d55e00", "#0072b2",
                    "#f0e442", "#999999"] * 8)
    hidden = {ob.id for ob in sc.unknown_obstacles}
    colour_of = {}
    series = ranges(inp, every)
    for ident, r in series.items():
        colour_of[ident] = next(colours)
        kind = "hidden" if ident in hidden else "moving"
        ax.plot(times, r, color=colour_of[ident], lw=1.4, ls="-" if kind == "hidden" else "--",
                label=f"{ident} ({kind})")
    ax.axhline(sc.sensor_range, color="k", lw=1.2, ls=":",
               label=f"sonar range {sc.sensor_range:g} m")
    for d in found:
        k = min(int(np.searchsorted(times, d.t)), len(times) - 1)
        r = series[d.ident][k]
        ax.plot(d.t, r, "o", color=colour_of[d.ident], mec="k", ms=8, zorder=5)
        ax.annotate(f"{d.ident} seen", (d.t, r), xytext=(4, 6), textcoords="offset points",
                    fontsize=8.5)
    first = True
    for rp in inp.replans:
        if rp.status == "REPLANNED":
            ax.axvline(rp.t, color="#00a087", lw=1.0, alpha=0.8,
                       label="re-plan: REPLANNED" if first else None)
            first = False
    fallbacks = [rp.t for rp in inp.replans if rp.status == "NO_SAFE_REPLAN"]
    for i, t in enumerate(fallbacks):
        ax.axvline(t, color="k", lw=0.8, ls="--",
                   label="re-plan: NO_SAFE_REPLAN" if i == 0 else None)
    ax.set_ylim(0.0, 3.0 * sc.sensor_range)
    _finish(ax, "sonar: range to hidden and moving obstacles (o: first detection)", "range (m)",
            float(inp.t[-1]))
