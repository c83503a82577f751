"""The large bodies' JSON: the fast encoder's bytes read back as the content, and a
non-finite number never becomes JSON."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rksp.planner.core.trajectory import Trajectory
from rksp.service.wire_json import encode


def test_a_plans_samples_read_back_exactly() -> None:
    rng = np.random.default_rng(0)
    n = 200
    trajectory = Trajectory(0.1 * np.arange(n), rng.normal(size=(n, 12)) * 1e3,
                            rng.normal(size=(n, 3)))
    content = {"trajectory": trajectory.to_samples(), "status": "EXACT", "stats": {"n": n}}
    body = encode(content)
    assert json.loads(body) == content          # every float round-trips bit for bit


def test_non_finite_numbers_are_refused() -> None:
    for bad in (math.inf, -math.inf, math.nan):
        with pytest.raises(ValueError):
            encode({"stats": {"min_clearance_m": bad}})


def test_the_words_in_a_text_are_only_text() -> None:
    content = {"message": "NaN and Infinity are refused", "x": 1.5}
    assert json.loads(encode(content)) == content
