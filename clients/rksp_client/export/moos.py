"""MOOS-IvP: a plan as pHelmIvP behaviours (a ``.bhv`` fragment).

MOOS-IvP's local grid has x east and y north (m) and depth positive down, so a
plan's NED sample ``(north, east, depth)`` is the point ``x = east, y = north``
at ``depth``.  The output is

- one ``BHV_Waypoint`` whose ``points = x,y:x,y:...`` are the plan's samples
  reduced to a polyline within ``tolerance_m`` (default 1 m) of the planned path
  in x, y and depth (Ramer-Douglas-Peucker).  The reduction is of the
  trajectory, not of the plan's waypoints: the helm flies straight legs, and a
  refined plan curves between its waypoints, so straight legs between those
  could cut corners the plan was checked to keep clear of; within 1 m they do
  not (the scenario's clearance is 2 m on the built-in scenarios).  The start
  (where the vehicle is) is not a point: the first point is the first leg's end.
- a depth schedule: one ``BHV_ConstantDepth`` per leg, active while the waypoint
  behaviour pursues that leg's end (``WPT_INDEX``, which BHV_Waypoint posts,
  0 for the first point), holding the depth planned there, with
  ``duration = no-time-limit`` (the behaviour's default duration is 0);
  a comment table gives each point's plan time, depth and speed.
- the helm's ``speed``: the plan's median speed through the water (m/s).

The behaviours are gated on ``DEPLOY = true`` as in the MOOS-IvP examples.  The
local grid's origin (``LatOrigin``, ``LongOrigin`` of the ``.moos`` file) is
printed when given.
"""

from __future__ import annotations

import math
import statistics

from rksp_client.export._geometry import number, simplify
from rksp_client.export._input import ExportError, PlanData

#: m, the largest distance between the planned path and the helm's polyline
DEFAULT_TOLERANCE_M = 1.0
#: m, the waypoint behaviour's capture and slip radii and its track-line lead
CAPTURE_RADIUS_M, SLIP_RADIUS_M, LEAD_M = 5.0, 15.0, 8.0


def _water_speed(data: PlanData) -> float:
    """The median speed through the water (m/s) of the plan's samples."""
    return statistics.median(math.hypot(*s.velocity_water) for s in data.samples)


def _header(data: PlanData, count: int, tolerance_m: float,
            origin: tuple[float, float] | None) -> list[str]:
    lines = [
        "// rksp plan for the MOOS-IvP helm (pHelmIvP behaviour file fragment)",
        "// local grid: x east (m), y north (m); depth (m) positive down",
        f"// plan: {data.name or 'unnamed'}, status {data.status or 'unknown'}, refinement"
        f" {data.refinement or 'unknown'}, {number(data.duration_s, 1)} s,"
        f" {number(data.length_m, 1)} m",
        f"// points: the trajectory reduced to {count} points within"
        f" {number(tolerance_m, 3)} m of it (x, y, depth); the start is not a point",
    ]
    if origin is not None:
        lines.append(f"// local grid origin (the .moos file): LatOrigin = {number(origin[0], 9)},"
                     f" LongOrigin = {number(origin[1], 9)}")
    return lines


def _waypoint_block(points: str, speed: float) -> list[str]:
    return [
        "Behavior = BHV_Waypoint",
        "{",
        "  name           = rksp_path",
        "  pwt            = 100",
        "  condition      = DEPLOY = true",
        "  endflag        = RKSP_PATH_DONE = true",
        f"  speed          = {number(speed, 3)}",
        f"  capture_radius = {number(CAPTURE_RADIUS_M, 1)}",
        f"  slip_radius    = {number(SLIP_RADIUS_M, 1)}",
        f"  lead           = {number(LEAD_M, 1)}",
        f"  points         = {points}",
        "}",
    ]


def _depth_block(index: int, depth: float) -> list[str]:
    return [
        "Behavior = BHV_ConstantDepth",
        "{",
        f"  name      = rksp_depth_{index}",
        "  pwt       = 100",
        "  condition = DEPLOY = true",
        f"  condition = WPT_INDEX = {index}",
        "  duration  = no-time-limit",
        f"  depth     = {number(depth, 2)}",
        "}",
    ]


def moos_behaviors(data: PlanData, *, tolerance_m: float = DEFAULT_TOLERANCE_M,
                   origin: tuple[float, float] | None = None) -> str:
    """The ``.bhv`` text of the plan ``data`` (see the module docstring);
    :class:`ExportError` on ``tolerance_m`` unless a finite number > 0 (m)."""
    if (isinstance(tolerance_m, bool) or not isinstance(tolerance_m, int | float)
            or not math.isfinite(tolerance_m) or tolerance_m <= 0.0):
        raise ExportError("tolerance_m", f"must be a finite number > 0 (m), got {tolerance_m!r}")
    samples = data.samples
    kept = simplify([s.position for s in samples], tolerance_m)[1:] or [0]
    points = ":".join(f"{number(samples[k].position[1], 2)},{number(samples[k].position[0], 2)}"
                      for k in kept)
    lines = _header(data, len(kept), tolerance_m, origin)
    lines += ["", *_waypoint_block(points, _water_speed(data)), "",
              "// depth schedule: WPT_INDEX, the point's x_east_m, y_north_m, depth_m, plan"
              " time t_s and speed through the water speed_mps",
              "//   index  x_east_m  y_north_m  depth_m  t_s  speed_mps"]
    for index, k in enumerate(kept):
        s = samples[k]
        lines.append(f"//   {index}  {number(s.position[1], 2)}  {number(s.position[0], 2)}"
                     f"  {number(s.position[2], 2)}  {number(s.t, 2)}"
                     f"  {number(math.hypot(*s.velocity_water), 3)}")
    for index, k in enumerate(kept):
        lines += ["", *_depth_block(index, samples[k].position[2])]
    return "\n".join(lines) + "\n"
