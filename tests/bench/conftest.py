"""The OMPL peer driver for the bench tests: built by ``bench/peers/build.sh`` when missing
(it installs Debian's libompl-dev as root, then compiles: about a minute on a fresh
machine; CI runs the script before the tests)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from bench.harness.peers import driver

BUILD = Path(__file__).resolve().parents[2] / "bench" / "peers" / "build.sh"


@pytest.fixture(scope="session")
def peer_driver() -> Path:
    """The built driver (building it first when it is not)."""
    found = driver()
    if found is None:
        done = subprocess.run(["bash", str(BUILD)], capture_output=True, text=True,
                              check=False, timeout=900)
        assert done.returncode == 0, f"bench/peers/build.sh failed: {done.stderr[-2000:]}"
        found = driver()
    assert found is not None, "bench/peers/build.sh ran but built no driver"
    return found
