"""Polyline reduction and number formatting shared by the exporters (pure Python)."""

from __future__ import annotations

import math
from collections.abc import Sequence

Point = Sequence[float]


def _offset(p: Point, a: Point, b: Point) -> float:
    """Distance (m) from ``p`` to the segment ``a``-``b`` (any dimension)."""
    ab = [bi - ai for ai, bi in zip(a, b, strict=True)]
    ap = [pi - ai for ai, pi in zip(a, p, strict=True)]
    span = sum(c * c for c in ab)
    s = 0.0 if span == 0.0 else max(0.0, min(1.0, sum(u * v for u, v in zip(ab, ap,
                                                                          strict=True)) / span))
    return math.dist(p, [ai + s * c for ai, c in zip(a, ab, strict=True)])


def simplify(points: Sequence[Point], tolerance: float) -> list[int]:
    """Indices of the points of a Ramer-Douglas-Peucker reduction of the polyline
    ``points``: every dropped point lies within ``tolerance`` (m) of the reduced
    polyline's segment that spans it; the first and last points are always kept."""
    if len(points) <= 2:
        return list(range(len(points)))
    keep = {0, len(points) - 1}
    spans = [(0, len(points) - 1)]
    while spans:
        first, last = spans.pop()
        worst, at = -1.0, -1
        for k in range(first + 1, last):
            d = _offset(points[k], points[first], points[last])
            if d > worst:
                worst, at = d, k
        if at >= 0 and worst > tolerance:
            keep.add(at)
            spans.extend([(first, at), (at, last)])
    return sorted(keep)


def clean(value: float, digits: int) -> float:
    """``value`` rounded to ``digits`` decimals, without a negative zero."""
    return round(value, digits) + 0.0


def number(value: float, digits: int) -> str:
    """``value`` with at most ``digits`` decimals, trailing zeros dropped (``12.5``)."""
    text = f"{clean(value, digits):.{digits}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text
