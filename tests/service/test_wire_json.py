"""The large bodies' JSON: the fast encoder's bytes read back as the content, and a
non-finite number never becomes JSON."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rksp.planner.core.trajectory import Trajectory
from rksp.service.wire_json import encode, finite_samples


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


def _trajectory(n: int = 300) -> Trajectory:
    rng = np.random.default_rng(1)
    return Trajectory(0.1 * np.arange(n), rng.normal(size=(n, 12)) * 1e3,
                      rng.normal(size=(n, 3)) * 1e-7, rng.normal(size=(n, 3)))


def test_checked_samples_are_written_by_the_fast_path_and_read_back_exactly() -> None:
    trajectory = _trajectory()
    samples = finite_samples(trajectory)
    assert samples == trajectory.to_samples()
    content = {"plan_id": "p", "section": samples, "stats": {"NaN": "a word"}, "n": 3}
    assert json.loads(encode(content)) == {**content, "section": trajectory.to_samples()}
    assert json.loads(encode({"section": samples})) == {"section": trajectory.to_samples()}


def test_a_non_finite_sample_is_refused_before_encoding_and_the_rest_still_scanned() -> None:
    trajectory = _trajectory()
    trajectory.states[7, 4] = math.nan
    with pytest.raises(ValueError, match="the section holds a non-finite number"):
        finite_samples(trajectory, "the section")
    with pytest.raises(ValueError):
        encode({"section": finite_samples(_trajectory()), "stats": {"x": math.inf}})
