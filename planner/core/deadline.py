"""Termination conditions: a wall-time budget and an iteration cap."""

from __future__ import annotations

import time
from dataclasses import dataclass, field


@dataclass
class Termination:
    """Stops a planner after ``time_budget`` seconds or ``max_iterations`` iterations."""

    time_budget: float
    max_iterations: int
    started: float = field(default_factory=time.perf_counter)

    def __post_init__(self) -> None:
        if self.time_budget <= 0.0:
            raise ValueError("time_budget must be positive")
        if self.max_iterations < 1:
            raise ValueError("max_iterations must be >= 1")

    def elapsed(self) -> float:
        """Seconds since the condition was created."""
        return time.perf_counter() - self.started

    def reason(self, iteration: int) -> str | None:
        """``"time_budget"`` or ``"iteration_cap"`` once reached, else None."""
        if iteration >= self.max_iterations:
            return "iteration_cap"
        if self.elapsed() >= self.time_budget:
            return "time_budget"
        return None
