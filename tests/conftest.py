"""Shared fixtures: one compiled simulator per test session."""

from __future__ import annotations

import pytest

from rksp.dynamics.simulator import ClosedLoopSimulator


@pytest.fixture(scope="session")
def sim() -> ClosedLoopSimulator:
    return ClosedLoopSimulator()
