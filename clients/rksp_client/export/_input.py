"""What every exporter reads: a plan's samples, checked, and the export's error.

A plan comes as the JSON object ``rksp plan -o`` writes or the service returns
(its ``trajectory`` a list of samples of docs/scenario-format.md) or as the
client's typed :class:`~rksp_client.types.Plan`.  Its samples are validated
once, by the wire model :class:`~rksp_client.types.Sample` (finite numbers,
three-vectors, the controls), and must be in increasing time; anything else is
an :class:`ExportError` naming the field.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from pydantic import TypeAdapter, ValidationError

from rksp_client.types import Plan, Sample

_SAMPLES: TypeAdapter[list[Sample]] = TypeAdapter(list[Sample])


class ExportError(ValueError):
    """A plan (or an export option) that cannot be exported: ``field`` is its JSON path
    (``trajectory[3].position``, ``origin``, ``format``), ``message`` the reason."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


@dataclass(frozen=True)
class PlanData:
    """The validated samples of a plan (increasing ``t``, s) with its ``status``,
    ``refinement`` and ``name`` (the scenario's, when the plan carries one; else None)."""

    samples: tuple[Sample, ...]
    status: str | None
    refinement: str | None
    name: str | None

    @property
    def duration_s(self) -> float:
        """s from the first sample to the last."""
        return self.samples[-1].t - self.samples[0].t

    @property
    def length_m(self) -> float:
        """m along the polyline through the samples' positions."""
        points = [s.position for s in self.samples]
        return sum(math.dist(a, b) for a, b in itertools.pairwise(points))


def _location(loc: Sequence[int | str]) -> str:
    """A pydantic error location ``(3, 'controls', 'thrust')`` as
    ``trajectory[3].controls.thrust``."""
    path = "trajectory"
    for part in loc:
        path += f"[{part}]" if isinstance(part, int) else f".{part}"
    return path


def _validated(raw: Any) -> tuple[Sample, ...]:
    """The samples of a decoded ``trajectory``, or :class:`ExportError` naming the
    first bad field."""
    if not isinstance(raw, list):
        raise ExportError("trajectory", f"must be a list of samples, got {type(raw).__name__}")
    if not raw:
        raise ExportError("trajectory", "is empty: the plan has no trajectory to export"
                                        " (a plan that failed has none)")
    try:
        samples = _SAMPLES.validate_python(raw)
    except ValidationError as err:
        first = err.errors()[0]
        raise ExportError(_location(first["loc"]), first["msg"]) from None
    return tuple(samples)


def _in_time_order(samples: Sequence[Sample]) -> None:
    for k in range(1, len(samples)):
        if not samples[k].t > samples[k - 1].t:
            raise ExportError(f"trajectory[{k}].t",
                              f"must exceed the previous sample's t ({samples[k - 1].t:g} s),"
                              f" got {samples[k].t:g}")


def _text(raw: Mapping[str, Any], key: str) -> str | None:
    value = raw.get(key)
    return value if isinstance(value, str) else None


def plan_data(plan: Mapping[str, Any] | Plan) -> PlanData:
    """The validated samples and labels of ``plan`` (see the module docstring).

    Raises
    ------
    ExportError
        No trajectory, an empty one, a malformed sample (its path named), or samples
        out of time order.
    """
    status: str | None
    refinement: str | None
    name: str | None = None
    if isinstance(plan, Plan):
        samples: tuple[Sample, ...] = tuple(plan.trajectory)
        if not samples:
            raise ExportError("trajectory", "is empty: the plan has no trajectory to export"
                                            " (a plan that failed has none)")
        status, refinement = plan.status, plan.refinement
    elif isinstance(plan, Mapping):
        if "trajectory" not in plan:
            raise ExportError("trajectory", "missing: not a plan (expected the JSON object"
                                            " of rksp plan -o or of the service)")
        samples = _validated(plan["trajectory"])
        status, refinement = _text(plan, "status"), _text(plan, "refinement")
        scenario = plan.get("scenario")
        if isinstance(scenario, Mapping):
            name = _text(scenario, "name")
    else:
        raise ExportError("plan", f"must be a plan object (a JSON mapping or"
                                  f" rksp_client.Plan), got {type(plan).__name__}")
    _in_time_order(samples)
    return PlanData(samples, status, refinement, name)


def checked_origin(origin: Any) -> tuple[float, float]:
    """``origin`` as ``(lat_deg, lon_deg)``: two finite numbers, latitude within +-89.9
    deg (the east axis of a tangent plane is undefined at the poles), longitude within
    +-180 deg; :class:`ExportError` on ``origin`` otherwise."""
    if origin is None:
        raise ExportError("origin", "required: the latitude and longitude (deg) of the"
                                    " plan's NED origin")
    if isinstance(origin, str | bytes) or not isinstance(origin, Sequence) or len(origin) != 2:
        raise ExportError("origin", f"must be (lat_deg, lon_deg), got {origin!r}")
    values = []
    for name, value in zip(("latitude", "longitude"), origin, strict=True):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ExportError("origin", f"{name} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ExportError("origin", f"{name} must be finite, got {value}")
        values.append(float(value))
    lat, lon = values
    if abs(lat) > 89.9:
        raise ExportError("origin", f"latitude must be within +-89.9 deg, got {lat:g}")
    if abs(lon) > 180.0:
        raise ExportError("origin", f"longitude must be within +-180 deg, got {lon:g}")
    return lat, lon
