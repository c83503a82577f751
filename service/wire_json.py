"""The JSON bytes of the service's large bodies (plans, re-plan answers).

The standard library's encoder takes about 100 ms for a plan of 3,500 samples;
``pydantic_core.to_json`` takes a few. That encoder writes a non-finite number
as a JavaScript constant (``Infinity``, ``NaN``), which is not JSON. So a body
holding either word, in a number or in a text, goes through the strict
standard encoder instead. That encoder raises ``ValueError`` on a non-finite
number: nothing non-finite reaches a client as JSON.

A trajectory's samples are most of a body. :func:`finite_samples` checks their
arrays (``ValueError`` on a non-finite number) and marks the samples so; such a
list is written by ``orjson`` (2.0 ms for 3,400 samples against 4.7 ms) and not
scanned for the two words (2 ms more): the scan covers the rest of the body.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import orjson
import pydantic_core

from rksp.planner.core.trajectory import Trajectory

#: what the fast encoder writes for a non-finite number
_NON_FINITE = (b"Infinity", b"NaN")


class FiniteSamples(list[dict[str, Any]]):
    """A trajectory's samples whose every number was checked finite (made only by
    :func:`finite_samples`)."""


def finite_samples(trajectory: Trajectory, what: str = "the trajectory") -> FiniteSamples:
    """``trajectory``'s samples of the shared format, checked finite; ``ValueError``
    naming ``what`` when a number is not (never expected of a simulated plan, so
    never answered as if it were one)."""
    arrays = (trajectory.t, trajectory.states, trajectory.controls, trajectory.water_velocity)
    if not all(np.isfinite(a).all() for a in arrays):
        raise ValueError(f"{what} holds a non-finite number")
    return FiniteSamples(trajectory.to_samples())


def encode(content: Any) -> bytes:
    """``content`` (dicts, lists, strings, numbers, booleans, None) as compact JSON
    bytes; ``ValueError`` when it holds a non-finite number.  The values of a dict
    that are :class:`FiniteSamples` are written last, by ``orjson``."""
    if not isinstance(content, dict):
        return _checked(content)
    samples = {k: v for k, v in content.items() if isinstance(v, FiniteSamples)}
    if not samples:
        return _checked(content)
    head = _checked({k: v for k, v in content.items() if k not in samples})
    tail = b",".join(orjson.dumps(k) + b":" + orjson.dumps(v) for k, v in samples.items())
    return head[:-1] + (b"," if len(head) > 2 else b"") + tail + b"}"


def _checked(content: Any) -> bytes:
    body = pydantic_core.to_json(content)
    if any(word in body for word in _NON_FINITE):
        return json.dumps(content, allow_nan=False, ensure_ascii=False,
                          separators=(",", ":")).encode()
    return body
