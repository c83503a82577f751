"""The JSON bytes of the service's large bodies (plans, re-plan answers).

The standard library's encoder takes about 100 ms for a plan of 3,500 samples;
``pydantic_core.to_json`` takes a few. That encoder writes a non-finite number
as a JavaScript constant (``Infinity``, ``NaN``), which is not JSON. So a body
holding either word, in a number or in a text, goes through the strict
standard encoder instead. That encoder raises ``ValueError`` on a non-finite
number: nothing non-finite reaches a client as JSON.

A trajectory's samples are most of a body. :func:`finite_samples` checks their
arrays (``ValueError`` on a non-finite number) and wraps the trajectory so; such a
block is not scanned for the two words (2 ms more for 3,400 samples): the scan
covers the rest of the body.  It is written straight from its arrays: ``orjson``
writes all the numbers at once and one byte template per sample puts them in
the shared format's objects, the same bytes as ``orjson`` gives the samples as
Python objects, without building those (a re-plan answer's 3,186 samples: 10-12
against 13 ms; a re-plan's refinement, which keeps only the answer's stats, no
longer writes its samples at all).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np
import orjson
import pydantic_core

from rksp.planner.core.trajectory import Trajectory

#: what the fast encoder writes for a non-finite number
_NON_FINITE = (b"Infinity", b"NaN")


#: one sample of the shared format, its 19 numbers in :func:`_columns` order
_SAMPLE = (b'{"t":%s,"position":[%s,%s,%s],"attitude":[%s,%s,%s],"velocity":[%s,%s,%s],'
           b'"velocity_water":[%s,%s,%s],"rates":[%s,%s,%s],'
           b'"controls":{"rudder":%s,"elevator":%s,"thrust":%s}}')


@dataclass(frozen=True)
class FiniteSamples:
    """A trajectory whose every number was checked finite, as the shared format's
    samples (made only by :func:`finite_samples`)."""

    trajectory: Trajectory

    def as_list(self) -> list[dict[str, Any]]:
        """The samples as JSON objects (:meth:`Trajectory.to_samples`)."""
        return self.trajectory.to_samples()

    def to_json(self) -> bytes:
        """The samples as a JSON array: the bytes ``orjson`` writes for
        :meth:`as_list`, from the arrays without the objects."""
        n = len(self.trajectory.t)
        if not n:
            return b"[]"
        numbers = orjson.dumps(_columns(self.trajectory).ravel(),
                               option=orjson.OPT_SERIALIZE_NUMPY)
        return b"[" + b",".join([_SAMPLE] * n) % tuple(numbers[1:-1].split(b",")) + b"]"


def _columns(trajectory: Trajectory) -> np.ndarray:
    """(N, 19): t (to 1 us, as :meth:`Trajectory.to_samples` writes it), position,
    attitude, velocity, velocity through the water, rates, rudder, elevator, thrust."""
    s = trajectory.states
    return np.column_stack([np.round(trajectory.t, 6), s[:, 0:9], trajectory.water_velocity,
                            s[:, 9:12], trajectory.controls]).astype(np.float64, copy=False)


def finite_samples(trajectory: Trajectory, what: str = "the trajectory") -> FiniteSamples:
    """``trajectory``'s samples of the shared format, checked finite; ``ValueError``
    naming ``what`` when a number is not (never expected of a simulated plan, so
    never answered as if it were one)."""
    arrays = (trajectory.t, trajectory.states, trajectory.controls, trajectory.water_velocity)
    if not all(np.isfinite(a).all() for a in arrays):
        raise ValueError(f"{what} holds a non-finite number")
    return FiniteSamples(trajectory)


def encode(content: Any) -> bytes:
    """``content`` (dicts, lists, strings, numbers, booleans, None) as compact JSON
    bytes; ``ValueError`` when it holds a non-finite number.  The values of a dict
    that are :class:`FiniteSamples` are written last, from their arrays."""
    if not isinstance(content, dict):
        return _checked(content)
    samples = {k: v for k, v in content.items() if isinstance(v, FiniteSamples)}
    if not samples:
        return _checked(content)
    head = _checked({k: v for k, v in content.items() if k not in samples})
    tail = b",".join(orjson.dumps(k) + b":" + v.to_json() for k, v in samples.items())
    return head[:-1] + (b"," if len(head) > 2 else b"") + tail + b"}"


def _checked(content: Any) -> bytes:
    body = pydantic_core.to_json(content)
    if any(word in body for word in _NON_FINITE):
        return json.dumps(content, allow_nan=False, ensure_ascii=False,
                          separators=(",", ":")).encode()
    return body
