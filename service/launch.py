"""``rksp serve`` and ``rksp worker`` as child processes: start, wait until ready, stop.

For whatever needs a real server on loopback (the end-to-end tests, the service
benchmark, a notebook): :class:`ServerProcess` runs ``python -m rksp.service.cli
serve`` on a free port with its own data directory and ``RKSP_*`` settings (the
caller's own ``RKSP_*`` variables are not passed on, so a test's server is
what the test says), logs its stderr to a file (a pipe nobody reads would
block it), waits for ``/readyz``, and on :meth:`ServerProcess.stop` terminates
it and reaps any worker process it left (Linux ``/proc``).  :class:`WorkerProcess`
runs ``rksp worker`` (a scale-out worker; :meth:`WorkerProcess.
kill` takes its work horse down with it, as a lost machine would).
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Mapping
from pathlib import Path
from typing import Any


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


class ServerProcess:
    """A ``rksp serve`` child on 127.0.0.1 with data directory ``data_dir`` and the
    ``RKSP_*`` settings ``env`` (default one planning worker, one re-planning process,
    no warm whole-plan solvers, and the planning worker at its niceness only, not under
    ``SCHED_IDLE``: the tests' servers share the cores with the other test process,
    whose work would otherwise leave their plans no core until their budgets ran out;
    the service bench asks for the policy as the server's default has it)."""

    def __init__(self, data_dir: Path, env: Mapping[str, str] | None = None,
                 ready_timeout_s: float = 180.0) -> None:
        self.data_dir = Path(data_dir)
        # no warm whole-plan solvers unless asked: the tests start many servers
        self.env = {"RKSP_WORKERS": "1", "RKSP_REPLAN_WORKERS": "1",
                    "RKSP_WARM_NODE_COUNTS": "none", "RKSP_PLANNING_IDLE": "0", **(env or {})}
        self.ready_timeout_s = ready_timeout_s
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log = self.data_dir / "server.log"
        self.process: subprocess.Popen[bytes] | None = None
        self.ready: dict[str, Any] = {}

    def start(self) -> float:
        """Start the server and wait for ``/readyz`` 200; the seconds that took (its body
        is kept in :attr:`ready`).  ``RuntimeError`` with the log when it exits or is not
        ready within ``ready_timeout_s``."""
        self.data_dir.mkdir(parents=True, exist_ok=True)
        env = {k: v for k, v in os.environ.items() if not k.startswith("RKSP_")}
        env.update(RKSP_DATA_DIR=str(self.data_dir), **self.env)
        started = time.perf_counter()
        with self.log.open("ab") as log:
            self.process = subprocess.Popen(
                [sys.executable, "-m", "rksp.service.cli", "serve", "--port", str(self.port)],
                env=env, stdout=subprocess.DEVNULL, stderr=log)
        while time.perf_counter() - started < self.ready_timeout_s:
            body = self._readyz()
            if body is not None:
                self.ready = body
                return time.perf_counter() - started
            if self.process.poll() is not None:
                raise RuntimeError(f"the server exited:\n{self.log.read_text(errors='replace')}")
            time.sleep(0.05)
        self.stop()
        raise RuntimeError(f"the server was not ready in {self.ready_timeout_s:g} s")

    def _readyz(self) -> dict[str, Any] | None:
        try:
            with urllib.request.urlopen(f"{self.url}/readyz", timeout=2.0) as reply:
                body: dict[str, Any] = json.loads(reply.read())
                return body
        except (urllib.error.URLError, OSError, ValueError):
            return None

    def stop(self) -> None:
        """Terminate the server (killed after 30 s) and any worker it left behind."""
        if self.process is None:
            return
        children = descendants(self.process.pid)
        self.process.terminate()
        try:
            self.process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(timeout=30)
        self.process = None
        reap(children)



class WorkerProcess:
    """A ``rksp worker`` child named ``name`` with the ``RKSP_*`` settings ``env``
    (which must name ``RKSP_REDIS_URL``), logging to ``log``."""

    def __init__(self, name: str, env: Mapping[str, str], log: Path,
                 ready_timeout_s: float = 180.0) -> None:
        self.name, self.env, self.log = name, dict(env), Path(log)
        self.ready_timeout_s = ready_timeout_s
        self.process: subprocess.Popen[bytes] | None = None

    def start(self) -> float:
        """Start the worker and wait until it serves the queue; the seconds that took."""
        self.log.parent.mkdir(parents=True, exist_ok=True)
        env = {k: v for k, v in os.environ.items() if not k.startswith("RKSP_")}
        env.update(self.env)
        started = time.perf_counter()
        offset = self.log.stat().st_size if self.log.exists() else 0
        with self.log.open("ab") as log:
            self.process = subprocess.Popen(
                [sys.executable, "-m", "rksp.service.cli", "worker", "--name", self.name],
                env=env, stdout=log, stderr=log)
        while time.perf_counter() - started < self.ready_timeout_s:
            with self.log.open("rb") as log:
                log.seek(offset)
                if b"Listening on" in log.read():
                    return time.perf_counter() - started
            if self.process.poll() is not None:
                raise RuntimeError(f"the worker exited:\n{self.log.read_text(errors='replace')}")
            time.sleep(0.05)
        self.kill()
        raise RuntimeError(f"the worker was not ready in {self.ready_timeout_s:g} s")

    def kill(self) -> None:
        """SIGKILL the worker and its work horse, as a lost machine would (the horse has
        a session of its own: RQ calls ``setsid``)."""
        if self.process is None:
            return
        for pid in [*descendants(self.process.pid), self.process.pid]:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
        self.process.wait(timeout=30)
        self.process = None

    def stop(self) -> None:
        """Stop the worker (SIGTERM: RQ's warm shut-down; killed after 30 s)."""
        if self.process is None:
            return
        self.process.terminate()
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.process.wait(timeout=30)
        self.kill()


def descendants(pid: int) -> list[int]:
    """The processes under ``pid`` (Linux ``/proc``; none elsewhere)."""
    found: list[int] = []
    for children in Path(f"/proc/{pid}/task").glob("*/children"):
        try:
            kids = [int(k) for k in children.read_text().split()]
        except (OSError, ValueError):
            continue
        for kid in kids:
            found += [kid, *descendants(kid)]
    return found


def reap(pids: list[int], grace_s: float = 5.0) -> None:
    """Kill those of ``pids`` still alive after ``grace_s`` s."""
    deadline = time.monotonic() + grace_s
    alive = list(pids)
    while alive and time.monotonic() < deadline:
        alive = [pid for pid in alive if _alive(pid)]
        time.sleep(0.1)
    for pid in alive:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except OSError:
        return False
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split()[2]
    except (OSError, IndexError):
        return True
    return state != "Z"
