"""The large bodies' JSON: the fast encoder's bytes read back as the content, and a
non-finite number never becomes JSON."""

from __future__ import annotations

import json
import math

import numpy as np
import orjson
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
    assert samples.as_list() == trajectory.to_samples()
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


def test_a_sample_block_is_the_bytes_orjson_writes_for_its_samples() -> None:
    # awkward numbers among them: signed zeros, tiny and huge magnitudes, integers,
    # times that round at 1 us; and a plan through the water (its own velocity column)
    trajectory = _trajectory(50)
    trajectory.states[0, :6] = [0.0, -0.0, 1e-300, -1e300, 5e-324, 123456789012345680.0]
    trajectory.controls[1] = [1.0, -2.0, 3e16]
    times = trajectory.t.copy()
    times[2] = 0.2000005
    water = np.random.default_rng(2).normal(size=(50, 3))
    for tr in (trajectory, Trajectory(times, trajectory.states, trajectory.controls, water)):
        block = finite_samples(tr)
        assert block.to_json() == orjson.dumps(tr.to_samples())
        assert json.loads(block.to_json()) == tr.to_samples()
    assert finite_samples(Trajectory(np.zeros(0), np.zeros((0, 12)), np.zeros((0, 3)))
                          ).to_json() == b"[]"
