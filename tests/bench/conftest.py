"""The OMPL peer driver for the bench tests: built by ``bench/peers/build.sh`` when missing
(it installs Debian's libompl-dev as root, then compiles: about a minute on a fresh
machine, the first time the suite needs it, in CI too).

The suite runs in two processes: the build is done under a file lock, and the driver
looked for again once the lock is held, so one process builds it and the other waits.
Two builds at once had one relink the binary while the other process's harness run was
using it, and that run's peer went through the Python fallback."""

from __future__ import annotations

import fcntl
import hashlib
import subprocess
import tempfile
from pathlib import Path

import pytest

from bench.harness.peers import driver

BUILD = Path(__file__).resolve().parents[2] / "bench" / "peers" / "build.sh"


@pytest.fixture(scope="session")
def peer_driver() -> Path:
    """The built driver (building it first when it is not, one process at a time)."""
    found = driver()
    if found is None:
        digest = hashlib.sha256(str(BUILD).encode()).hexdigest()[:16]
        lock = Path(tempfile.gettempdir()) / f"rksp-peer-build-{digest}.lock"
        with lock.open("w") as held:
            fcntl.flock(held, fcntl.LOCK_EX)          # released when the file closes
            found = driver()
            if found is None:
                done = subprocess.run(["bash", str(BUILD)], capture_output=True, text=True,
                                      check=False, timeout=900)
                assert done.returncode == 0, (
                    f"bench/peers/build.sh failed: {done.stderr[-2000:]}")
                found = driver()
    assert found is not None, "bench/peers/build.sh ran but built no driver"
    return found
