"""json_value: results become plain JSON, and no non-finite number reaches it."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from rksp.planner.core.trajectory import json_value


@dataclass(frozen=True)
class _Figures:
    least: float
    arrays: np.ndarray
    scalar: np.float64


def test_non_finite_numbers_become_null_and_the_rest_is_kept() -> None:
    value = _Figures(math.inf, np.array([1.0, np.nan, -np.inf]), np.float64(np.inf))
    assert json_value(value) == {"least": None, "arrays": [1.0, None, None], "scalar": None}
    assert json_value({"n": np.int64(3), "x": [0.5, float("nan")]}) == {"n": 3, "x": [0.5, None]}
    # strict JSON (no Infinity or NaN tokens) of the result
    json.dumps(json_value(value), allow_nan=False)
