"""The compiled-code cache stays bounded: the least recently used objects are evicted."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from rksp.dynamics.compiled import compile_native


def _function(k: int) -> ca.Function:
    x = ca.SX.sym("x", 2)
    return ca.Function(f"cache_probe_{k}", [x], [x * float(k + 1)])


def test_the_cache_keeps_at_most_its_limit_and_the_newest(tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("RKSP_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("RKSP_CACHE_MAX_FILES", "3")
    natives = [compile_native(_function(k)) for k in range(5)]
    assert all(native is not None for native in natives)
    kept = sorted(p.name.split("-")[0] for p in tmp_path.glob("*.so"))
    assert kept == ["cache_probe_2", "cache_probe_3", "cache_probe_4"]
    # a library whose file was evicted still runs in the process that loaded it
    first = natives[0]
    assert first is not None
    np.testing.assert_allclose(first(np.array([1.0, 2.0]))[0].ravel(), [1.0, 2.0])
