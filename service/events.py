"""Progress of plan jobs, from the worker processes to the server-sent event streams.

Workers put ``(plan_id, event)`` pairs on one process queue (handed to them when
they are spawned); a thread of the API process files them per plan (the last
``HISTORY`` of each kept, for streams that join late) and wakes the streams
waiting on that plan.  Events (each a JSON object with an ``event`` name):

- ``progress``: RKP's tree: ``iterations``, ``vertices``, ``best_distance_m``,
  ``elapsed_s`` and the ``budget_s``;
- ``first_path``: the first flyable path is stored (``version``, ``duration_s``,
  ``length_m``);
- ``refined``: NPO's answer is stored (``version``, ``refinement``);
- ``done``: the job ended (``status``: the plan status, or ``CANCELLED``).

Each event carries its index in the plan's history as its SSE ``id``; a
stream opened with ``Last-Event-ID: N`` starts after event N.

Cancellation flags are files ``DATA_DIR/cancelled/{plan_id}``, which the
worker's deadline looks at (at most every ``CANCEL_POLL_S``).
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections import OrderedDict, deque
from collections.abc import AsyncIterator, Callable
from pathlib import Path
from typing import Any

HISTORY = 200          # events kept per plan
PLANS_KEPT = 1000      # plans whose events are kept
CANCEL_POLL_S = 0.2    # s between two looks at a cancellation flag
HEARTBEAT_S = 15.0     # s of silence after which a stream sends a comment


class EventHub:
    """Per-plan event history and waiting streams, fed from ``queue`` by a thread."""

    def __init__(self, queue: Any) -> None:
        self._queue = queue
        self._lock = threading.Lock()
        self._history: OrderedDict[str, deque[dict[str, Any]]] = OrderedDict()
        self._counts: dict[str, int] = {}   # every event a plan ever had (history: the last)
        self._waiters: dict[str, list[tuple[asyncio.AbstractEventLoop, asyncio.Event]]] = {}
        self._thread = threading.Thread(target=self._pump, name="rksp-events", daemon=True)
        self._thread.start()

    def _pump(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            self.publish(*item)

    def publish(self, plan_id: str, event: dict[str, Any]) -> None:
        """File ``event`` under ``plan_id`` and wake its streams."""
        with self._lock:
            history = self._history.setdefault(plan_id, deque(maxlen=HISTORY))
            history.append(event)
            self._counts[plan_id] = self._counts.get(plan_id, 0) + 1
            self._history.move_to_end(plan_id)
            while len(self._history) > PLANS_KEPT:
                dropped, _ = self._history.popitem(last=False)
                self._counts.pop(dropped, None)
            waiters = list(self._waiters.get(plan_id, []))
        for loop, flag in waiters:
            loop.call_soon_threadsafe(flag.set)

    def indexed(self, plan_id: str) -> list[tuple[int, dict[str, Any]]]:
        """The kept events of ``plan_id`` with their index among all it ever had."""
        with self._lock:
            kept = list(self._history.get(plan_id, ()))
            first = self._counts.get(plan_id, 0) - len(kept)
        return [(first + i, event) for i, event in enumerate(kept)]

    async def stream(self, plan_id: str, after: int = -1
                     ) -> AsyncIterator[tuple[int, dict[str, Any]] | None]:
        """The plan's events as ``(index, event)``, past ones first (those after index
        ``after``: a client resuming with ``Last-Event-ID``), until ``done``; None after
        ``HEARTBEAT_S`` of silence (a keep-alive)."""
        loop, flag = asyncio.get_running_loop(), asyncio.Event()
        with self._lock:
            self._waiters.setdefault(plan_id, []).append((loop, flag))
        sent = max(after + 1, 0)
        try:
            while True:
                flag.clear()
                fresh = [(i, e) for i, e in self.indexed(plan_id) if i >= sent]
                for index, event in fresh:
                    yield index, event
                    if event.get("event") == "done":
                        return
                if fresh:
                    sent = fresh[-1][0] + 1
                try:
                    await asyncio.wait_for(flag.wait(), HEARTBEAT_S)
                except TimeoutError:
                    yield None
        finally:
            with self._lock:
                self._waiters[plan_id].remove((loop, flag))
                if not self._waiters[plan_id]:
                    del self._waiters[plan_id]

    def close(self) -> None:
        """Stop the filing thread."""
        self._queue.put(None)
        self._thread.join(timeout=5.0)


def cancel_flag(data_dir: Path, plan_id: str) -> Path:
    """The file whose existence cancels ``plan_id``'s job."""
    return data_dir / "cancelled" / plan_id


def cancelled_check(flag: Path) -> Callable[[], bool]:
    """A predicate telling whether ``flag`` exists, looking at most every
    ``CANCEL_POLL_S`` (a deadline asks it often)."""
    state = {"at": 0.0, "set": False}

    def check() -> bool:
        now = time.monotonic()
        if not state["set"] and now - state["at"] >= CANCEL_POLL_S:
            state["at"], state["set"] = now, flag.exists()
        return bool(state["set"])

    return check
