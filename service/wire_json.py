"""The JSON bytes of the service's large bodies (plans, re-plan answers).

The standard library's encoder takes about 100 ms for a plan of 3,500 samples;
``pydantic_core.to_json`` takes a few. That encoder writes a non-finite number
as a JavaScript constant (``Infinity``, ``NaN``), which is not JSON. So a body
holding either word, in a number or in a text, goes through the strict
standard encoder instead. That encoder raises ``ValueError`` on a non-finite
number: nothing non-finite reaches a client as JSON.
"""

from __future__ import annotations

import json
from typing import Any

import pydantic_core

#: what the fast encoder writes for a non-finite number
_NON_FINITE = (b"Infinity", b"NaN")


def encode(content: Any) -> bytes:
    """``content`` (dicts, lists, strings, numbers, booleans, None) as compact JSON
    bytes; ``ValueError`` when it holds a non-finite number."""
    body = pydantic_core.to_json(content)
    if any(word in body for word in _NON_FINITE):
        return json.dumps(content, allow_nan=False, ensure_ascii=False,
                          separators=(",", ":")).encode()
    return body
