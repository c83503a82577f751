"""Shared fixtures: one compiled simulator per test session."""

from __future__ import annotations

import pytest

from rksp.dynamics.simulator import ClosedLoopSimulator


@pytest.fixture(scope="session")
def sim() -> ClosedLoopSimulator:
    return ClosedLoopSimulator()


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Give schemathesis's per-operation tests their own node ids.

    Schemathesis 4.32 makes one test item per API operation, named
    ``test_...[POST /plan]``, but leaves every item the node id of the test function
    (pytest 9.2 builds node ids from the parent and the name only when none is given).
    pytest-xdist schedules items by node id, so all but one operation would silently
    not run; ``tests/service/test_fuzz.py`` checks that the ids are distinct."""
    for item in items:
        if type(item).__name__ == "SchemathesisFunction" and not item.nodeid.endswith("]"):
            item._id = item.parent.id.child(item.name)
