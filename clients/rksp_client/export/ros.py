"""ROS 2: a plan as a ``nav_msgs/msg/Path``, in JSON and in YAML.

The message is in ENU with the body FLU (REP-103; the world frame ``frame_id``,
``map`` by default, REP-105): positions ``(x, y, z)_ENU = (y, x, -z)_NED`` and
orientations converted as :mod:`rksp_client.export.frames` derives.  Each pose's
``header.stamp`` is its sample's plan time (s from the plan's start, split into
``sec`` and ``nanosec`` as ``builtin_interfaces/msg/Time``); the path's own stamp
is the first sample's.  Add the mission's start time to make them absolute.

Poses are the plan's samples at most ``period_s`` (default 1 s, about 1.5 m at
cruise speed) apart, the last sample always kept: a plan's 0.1 s samples make a
message ten times longer with nothing a path follower needs.

The YAML is a mapping of the message's fields, what ``ros2 topic pub TOPIC
nav_msgs/msg/Path "$(cat path.yaml)"`` reads (a shell argument is limited to
128 KiB on Linux: about 500 poses; publish longer paths from a node).
"""

from __future__ import annotations

import json
import math
from typing import Any

from rksp_client.export import frames
from rksp_client.export._geometry import clean
from rksp_client.export._input import ExportError, PlanData

#: s, the longest gap between two poses of the path
DEFAULT_PERIOD_S = 1.0
#: decimals of positions (m, 1 mm) and of quaternion components
POSITION_DIGITS, QUATERNION_DIGITS = 3, 9


def _stamp(t: float) -> dict[str, int]:
    """``builtin_interfaces/msg/Time`` of ``t`` s (>= 0)."""
    nanoseconds = round(t * 1e9)
    return {"sec": nanoseconds // 1_000_000_000, "nanosec": nanoseconds % 1_000_000_000}


def _kept(data: PlanData, period_s: float) -> list[int]:
    """Indices of the samples kept: the first, then each one at least ``period_s`` after
    the last kept (within 1 ms), and the last."""
    samples, kept = data.samples, [0]
    for k in range(1, len(samples) - 1):
        if samples[k].t - samples[kept[-1]].t >= period_s - 1e-3:
            kept.append(k)
    if len(samples) > 1:
        kept.append(len(samples) - 1)
    return kept


def path_message(data: PlanData, *, frame_id: str = "map",
                 period_s: float = DEFAULT_PERIOD_S) -> dict[str, Any]:
    """The ``nav_msgs/msg/Path`` of the plan ``data`` as a mapping of its fields.

    Raises
    ------
    ExportError
        ``frame_id`` empty or with whitespace; ``period_s`` not a finite number >= 0;
        a sample's time before 0 (a stamp cannot be negative).
    """
    if not isinstance(frame_id, str) or not frame_id or any(c.isspace() for c in frame_id):
        raise ExportError("frame_id", f"must be a non-empty name without spaces, got"
                                      f" {frame_id!r}")
    if (isinstance(period_s, bool) or not isinstance(period_s, int | float)
            or not math.isfinite(period_s) or period_s < 0.0):
        raise ExportError("period_s", f"must be a finite number >= 0 (s), got {period_s!r}")
    if data.samples[0].t < 0.0:
        raise ExportError("trajectory[0].t", f"must be >= 0 s for a ROS stamp, got"
                                             f" {data.samples[0].t:g}")
    poses = []
    for k in _kept(data, float(period_s)):
        s = data.samples[k]
        east, north, up = frames.ned_to_enu((s.position[0], s.position[1], s.position[2]))
        q = frames.ned_attitude_to_enu(*s.attitude)
        poses.append({
            "header": {"stamp": _stamp(s.t), "frame_id": frame_id},
            "pose": {
                "position": {"x": clean(east, POSITION_DIGITS), "y": clean(north, POSITION_DIGITS),
                             "z": clean(up, POSITION_DIGITS)},
                "orientation": dict(zip("xyzw", (clean(c, QUATERNION_DIGITS) for c in q),
                                        strict=True)),
            },
        })
    return {"header": {"stamp": _stamp(data.samples[0].t), "frame_id": frame_id},
            "poses": poses}


def path_json(data: PlanData, *, frame_id: str = "map") -> str:
    """The path message as JSON (one object on one line)."""
    return json.dumps(path_message(data, frame_id=frame_id)) + "\n"


def _scalar(value: Any) -> str:
    """A YAML scalar: a string double-quoted; a float in fixed notation with a point
    (PyYAML, which ``ros2 topic pub`` uses, reads ``1e-05`` as a string)."""
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, float):
        text = f"{value:.{QUATERNION_DIGITS}f}".rstrip("0")
        return text + "0" if text.endswith(".") else text
    return str(value)


def _yaml_lines(value: Any, indent: int) -> list[str]:
    """Block-style YAML of nested mappings and lists of mappings of scalars."""
    pad, lines = " " * indent, []
    if isinstance(value, dict):
        for key, item in value.items():
            if isinstance(item, dict | list) and item:
                lines += [f"{pad}{key}:", *_yaml_lines(item, indent + 2)]
            else:
                lines.append(f"{pad}{key}: {_scalar(item) if item != [] else '[]'}")
    else:
        for item in value:
            inner = _yaml_lines(item, indent + 2)
            lines.append(f"{pad}- {inner[0].lstrip()}")
            lines += inner[1:]
    return lines


def path_yaml(data: PlanData, *, frame_id: str = "map") -> str:
    """The path message as a YAML mapping, for ``ros2 topic pub``."""
    comment = ("# nav_msgs/msg/Path in ENU (REP-103/105), body FLU; stamps are plan time"
               " (s from the plan's start)")
    return "\n".join([comment, *_yaml_lines(path_message(data, frame_id=frame_id), 0)]) + "\n"
