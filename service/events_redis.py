"""Progress and cancellation of plan jobs through Redis, for the scale-out runner.

With several API replicas and ``rksp worker`` processes on other machines, no
process queue or data directory is shared; Redis is.  Per plan:

- ``{prefix}events:{plan_id}``: a list of the plan's events as JSON (the last
  :data:`rksp.service.events.HISTORY` kept, expiring with the session's TTL).
  A worker appends (:class:`RedisEventSink`); any replica reads
  (:class:`RedisEventHub`), so a stream opened on replica B shows a plan that
  replica A queued.  Streams look for new events every ``POLL_S``.
- ``{prefix}cancel:{plan_id}``: set when a caller cancels; the worker's
  deadline looks at it (at most every ``CANCEL_POLL_S``).

The events and their SSE ids are those of :mod:`rksp.service.events`.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from collections.abc import AsyncIterator, Callable
from typing import Any

import redis

from rksp.service.events import CANCEL_POLL_S, HEARTBEAT_S, HISTORY

POLL_S = 0.1  # s between two looks of a stream at its plan's events


def events_key(prefix: str, plan_id: str) -> str:
    """The Redis list of a plan's events."""
    return f"{prefix}events:{plan_id}"


def count_key(prefix: str, plan_id: str) -> str:
    """The Redis counter of every event a plan ever had (the list keeps the last ones)."""
    return f"{prefix}events-n:{plan_id}"


def cancel_key(prefix: str, plan_id: str) -> str:
    """The Redis key whose existence cancels a plan's job."""
    return f"{prefix}cancel:{plan_id}"


class RedisEventSink:
    """Where a worker puts ``(plan_id, event)``: appended to the plan's event list."""

    def __init__(self, client: redis.Redis, prefix: str, ttl_s: float) -> None:
        self._redis, self._prefix, self._ttl_ms = client, prefix, int(ttl_s * 1000)

    def put(self, item: tuple[str, dict[str, Any]]) -> None:
        """Append ``event`` to ``plan_id``'s list (trimmed to the last ``HISTORY``)."""
        plan_id, event = item
        key, count = events_key(self._prefix, plan_id), count_key(self._prefix, plan_id)
        with self._redis.pipeline() as pipe:   # MULTI/EXEC: the list and its count agree
            pipe.rpush(key, json.dumps(event))
            pipe.ltrim(key, -HISTORY, -1)
            pipe.incr(count)
            pipe.pexpire(key, self._ttl_ms)
            pipe.pexpire(count, self._ttl_ms)
            pipe.execute()


def redis_cancel_check(client: redis.Redis, prefix: str) -> Callable[[str], Callable[[], bool]]:
    """For a plan id, the predicate telling whether its cancel key is set (looked up at
    most every ``CANCEL_POLL_S``; once set it stays set)."""

    def for_plan(plan_id: str) -> Callable[[], bool]:
        state = {"at": 0.0, "set": False}
        key = cancel_key(prefix, plan_id)

        def check() -> bool:
            now = time.monotonic()
            if not state["set"] and now - state["at"] >= CANCEL_POLL_S:
                state["at"] = now
                # Redis away for a moment: not cancelled as far as we know
                with contextlib.suppress(redis.RedisError):
                    state["set"] = bool(client.exists(key))
            return bool(state["set"])

        return check

    return for_plan


class RedisEventHub:
    """The API side: a plan's events from Redis, and streams of them (the interface
    of :class:`rksp.service.events.EventHub`)."""

    def __init__(self, client: redis.Redis, prefix: str, ttl_s: float) -> None:
        self._redis, self._prefix = client, prefix
        self._sink = RedisEventSink(client, prefix, ttl_s)

    def publish(self, plan_id: str, event: dict[str, Any]) -> None:
        """Append ``event`` to the plan's events (e.g. a cancellation the API decided)."""
        self._sink.put((plan_id, event))

    def indexed(self, plan_id: str) -> list[tuple[int, dict[str, Any]]]:
        """The kept events of ``plan_id`` with their index among all it ever had."""
        with self._redis.pipeline() as pipe:
            pipe.lrange(events_key(self._prefix, plan_id), 0, -1)
            pipe.get(count_key(self._prefix, plan_id))
            raw, count = pipe.execute()
        first = int(count or 0) - len(raw)
        return [(first + i, json.loads(item)) for i, item in enumerate(raw)]

    async def stream(self, plan_id: str, after: int = -1
                     ) -> AsyncIterator[tuple[int, dict[str, Any]] | None]:
        """The plan's events as ``(index, event)`` after index ``after``, until ``done``;
        None after ``HEARTBEAT_S`` of silence (a keep-alive)."""
        sent, quiet_since = max(after + 1, 0), time.monotonic()
        while True:
            fresh = [(i, e) for i, e in await asyncio.to_thread(self.indexed, plan_id)
                     if i >= sent]
            for index, event in fresh:
                yield index, event
                if event.get("event") == "done":
                    return
            if fresh:
                sent, quiet_since = fresh[-1][0] + 1, time.monotonic()
            elif time.monotonic() - quiet_since >= HEARTBEAT_S:
                quiet_since = time.monotonic()
                yield None
            await asyncio.sleep(POLL_S)

    def close(self) -> None:
        """Nothing to stop: the client belongs to the runner."""
