"""NPO fixtures: one line-of-sight simulator per session (the follower's)."""

from __future__ import annotations

import pytest

from rksp.dynamics.simulator import ClosedLoopSimulator


@pytest.fixture(scope="session")
def los_sim() -> ClosedLoopSimulator:
    """The default vehicle under line-of-sight guidance, compiled once."""
    return ClosedLoopSimulator(guidance="los")
