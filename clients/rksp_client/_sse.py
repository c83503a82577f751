"""A decoder of server-sent events (the ``text/event-stream`` of
``GET /plans/{id}/events``), fed line by line by either client.

The service sends each event as ``event: NAME`` and ``data: JSON`` lines ended
by a blank line, and a comment (``: keep-alive``) after 15 s of silence.  The
decoder gives each event as the JSON object of its data (which carries
``event``, the name, itself); data that is no JSON object comes as
``{"event": NAME, "data": TEXT}``.  Comments, ``id:`` and ``retry:`` lines are
ignored.  :class:`EventStream` is the synchronous client's iterator over them (the
asynchronous client's is an async generator of its own).
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

import httpx

from rksp_client._transport import Call, connection_error

#: the name of the event that ends a plan's stream
DONE = "done"


class SSEDecoder:
    """Lines in (without their line ending), events out."""

    def __init__(self) -> None:
        self._name: str | None = None
        self._data: list[str] = []

    def feed(self, line: str) -> dict[str, Any] | None:
        """Take one line; the event it completes (a blank line ends one), if any."""
        if not line:
            return self.flush()
        if line.startswith(":"):
            return None
        key, _, value = line.partition(":")
        value = value[1:] if value.startswith(" ") else value
        if key == "event":
            self._name = value
        elif key == "data":
            self._data.append(value)
        return None

    def flush(self) -> dict[str, Any] | None:
        """The event collected so far (at a blank line, or at the end of the stream)."""
        if not self._data:
            self._name = None
            return None
        text, name = "\n".join(self._data), self._name or "message"
        self._name, self._data = None, []
        try:
            event = json.loads(text)
        except json.JSONDecodeError:
            return {"event": name, "data": text}
        if not isinstance(event, dict):
            return {"event": name, "data": event}
        event.setdefault("event", name)
        return event


def is_done(event: dict[str, Any]) -> bool:
    """Whether ``event`` is the last of its stream."""
    return event.get("event") == DONE


class EventStream:
    """The server-sent events of one plan, each as a dict with its ``event`` name
    (``progress``, ``first_path``, ``refined``, ``done``); iteration ends after
    ``done``.  Iterate it to the end, or ``close()`` it (or use it in ``with``)."""

    def __init__(self, response: httpx.Response, call: Call) -> None:
        self._response, self._call = response, call

    def __iter__(self) -> Iterator[dict[str, Any]]:
        decoder = SSEDecoder()
        try:
            for line in self._response.iter_lines():
                event = decoder.feed(line)
                if event is not None:
                    yield event
                    if is_done(event):
                        return
            last = decoder.flush()
            if last is not None:
                yield last
        except httpx.TransportError as exc:
            raise connection_error(exc, self._call, 1) from exc
        finally:
            self.close()

    def close(self) -> None:
        """Close the stream's connection."""
        self._response.close()

    def __enter__(self) -> EventStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
