"""The one deadline: budgets, sub-deadlines that never outlive their parent, misuse."""

from __future__ import annotations

import math
import time

import pytest

from rksp.planner.core.deadline import Deadline


def test_budget_counts_down_and_expires() -> None:
    deadline = Deadline.after(0.05)
    assert not deadline.expired()
    assert 0.0 < deadline.remaining() <= 0.05
    time.sleep(0.06)
    assert deadline.expired()
    assert deadline.remaining() == 0.0
    assert deadline.elapsed() >= 0.06


def test_sub_deadlines_never_end_after_the_parent() -> None:
    parent = Deadline.after(1.0)
    assert parent.within(10.0).at == parent.at
    assert parent.within(0.1).at < parent.at
    assert parent.within(None) is parent
    half = parent.share(0.5)
    assert parent.at - 0.6 < half.at < parent.at - 0.4
    assert parent.share(1.0).at == pytest.approx(parent.at, abs=1e-9)
    assert half.started == parent.started


def test_never_has_unbounded_time_and_its_shares_too() -> None:
    never = Deadline.never()
    assert never.remaining() == math.inf and not never.expired()
    assert never.share(0.3).at == math.inf
    assert never.within(2.0).remaining() <= 2.0


@pytest.mark.parametrize("budget", [0.0, -1.0, math.nan, math.inf])
def test_a_budget_must_be_positive_and_finite(budget: float) -> None:
    with pytest.raises(ValueError, match="budget"):
        Deadline.after(budget)


def test_a_share_is_a_fraction() -> None:
    with pytest.raises(ValueError, match="fraction"):
        Deadline.after(1.0).share(1.5)
