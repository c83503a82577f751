"""Marine export formats of a plan, without a server or the planner: pure Python.

:func:`export_plan` turns a plan (the JSON object of ``rksp plan -o`` or of the
service, or the client's :class:`~rksp_client.types.Plan`) into the text of one
of :data:`EXPORT_FORMATS`:

- ``moos``: MOOS-IvP helm behaviours, a ``BHV_Waypoint`` (``points = x,y:...``,
  x east, y north) and a ``BHV_ConstantDepth`` schedule (:mod:`.moos`);
- ``ros-json``, ``ros-yaml``: a ROS 2 ``nav_msgs/msg/Path`` in ENU per REP-103/105
  (:mod:`.ros`; the frames in :mod:`.frames`);
- ``geojson``: a Feature with a LineString ``[lon, lat, -depth]``, from the local
  tangent plane at ``origin`` (:mod:`.geojson`);
- ``csv``: one row per sample, units in the header (:mod:`.csv`).

Bad input is an :class:`ExportError` (a ``ValueError``) naming the field.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from rksp_client.export import csv, geojson, moos, ros
from rksp_client.export._input import ExportError, PlanData, checked_origin, plan_data
from rksp_client.types import Plan

__all__ = ["EXPORT_FORMATS", "ExportError", "PlanData", "export_plan", "plan_data"]

#: the formats :func:`export_plan` writes
EXPORT_FORMATS = ("moos", "ros-json", "ros-yaml", "geojson", "csv")


def export_plan(plan: Mapping[str, Any] | Plan, fmt: str, *,
                origin: tuple[float, float] | None = None, frame_id: str = "map") -> str:
    """The text of ``plan`` in the format ``fmt``.

    Parameters
    ----------
    plan : the plan: a decoded plan JSON object (``trajectory`` = samples of
        docs/scenario-format.md) or a :class:`~rksp_client.types.Plan`.
    fmt : one of :data:`EXPORT_FORMATS`.
    origin : (latitude, longitude) in deg of the plan's NED origin, on the sea
        surface; required for ``geojson``, and noted in the ``moos`` output when given.
    frame_id : the ROS world frame of ``ros-json`` and ``ros-yaml`` (REP-105's ``map``).

    Raises
    ------
    ExportError
        ``format``: not one of :data:`EXPORT_FORMATS`; ``origin``: missing for
        ``geojson``, or not a valid latitude and longitude; ``frame_id``: empty or with
        spaces; ``trajectory...``: no trajectory, an empty one, a malformed sample or
        samples out of time order.
    """
    if fmt not in EXPORT_FORMATS:
        raise ExportError("format", f"must be one of {', '.join(EXPORT_FORMATS)}, got {fmt!r}")
    where = None if origin is None and fmt != "geojson" else checked_origin(origin)
    data = plan_data(plan)
    if fmt == "geojson":
        return geojson.feature_json(data, checked_origin(origin))
    if fmt == "moos":
        return moos.moos_behaviors(data, origin=where)
    if fmt == "ros-json":
        return ros.path_json(data, frame_id=frame_id)
    if fmt == "ros-yaml":
        return ros.path_yaml(data, frame_id=frame_id)
    return csv.samples_csv(data)
