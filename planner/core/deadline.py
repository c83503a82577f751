"""The one form of "time left": a wall-clock deadline created once per request.

A request's budget (s) becomes a :class:`Deadline` when the request starts;
every stage (RKP, pruning, the OCP's build and solve, the certificate, LRK's
methods) receives that deadline, or a sub-deadline of it, and asks it how much
is left.  A sub-deadline never ends after its parent, so no stage can spend
time its caller does not have.  Budgets are never turned back into new
deadlines further down.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

#: the clock of every deadline (monotonic, s)
clock: Callable[[], float] = time.perf_counter


@dataclass(frozen=True)
class Deadline:
    """A wall-clock instant ``at`` (``clock()`` s) by which a piece of work must end.

    Create one with :meth:`after` (a budget from now) or :meth:`never`; narrow it with
    :meth:`within` (at most so many seconds more) or :meth:`share` (a fraction of what
    is left).  ``started`` is when the root deadline was created, for elapsed times.
    """

    at: float
    started: float = field(default_factory=lambda: clock())
    cancelled: Callable[[], bool] | None = field(default=None, compare=False, repr=False)

    @classmethod
    def after(cls, budget: float, cancelled: Callable[[], bool] | None = None) -> Deadline:
        """The deadline ``budget`` s from now, passed at once when ``cancelled()`` turns
        true (the caller withdrew the request; sub-deadlines share it); ``ValueError``
        unless the budget is positive and finite (a misuse, not an outcome)."""
        if not math.isfinite(budget) or budget <= 0.0:
            raise ValueError(f"budget must be a positive number of seconds, got {budget!r}")
        now = clock()
        return cls(now + budget, now, cancelled)

    @property
    def was_cancelled(self) -> bool:
        """True when the work was withdrawn (see :meth:`after`)."""
        return self.cancelled is not None and self.cancelled()

    @classmethod
    def never(cls) -> Deadline:
        """A deadline that never passes (for work without a budget)."""
        return cls(math.inf)

    def remaining(self) -> float:
        """Seconds left (0 once passed or cancelled, ``inf`` for :meth:`never`)."""
        if self.was_cancelled:
            return 0.0
        return max(self.at - clock(), 0.0)

    def expired(self) -> bool:
        """True once the deadline has passed or the work was cancelled."""
        return clock() >= self.at or self.was_cancelled

    def elapsed(self) -> float:
        """Seconds since the root deadline was created."""
        return clock() - self.started

    def within(self, seconds: float | None) -> Deadline:
        """This deadline, or ``seconds`` from now if that comes sooner (None: unchanged)."""
        if seconds is None:
            return self
        return Deadline(min(self.at, clock() + max(seconds, 0.0)), self.started, self.cancelled)

    def share(self, fraction: float) -> Deadline:
        """A sub-deadline after ``fraction`` (0-1) of the time left now."""
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"fraction must be within [0, 1], got {fraction!r}")
        if math.isinf(self.at):
            return self
        now = clock()
        return Deadline(min(self.at, now + fraction * max(self.at - now, 0.0)), self.started,
                        self.cancelled)
