"""The service's settings: every ``RKSP_*`` environment variable, read in one place.

:meth:`Settings.from_env` is called by whoever starts the service (``rksp
serve``, a test), never at import time; :func:`rksp.service.app.create_app`
takes the result.  A malformed value raises :class:`SettingsError` naming the
variable and the reason, before anything starts.

| variable | meaning | default |
|---|---|---|
| ``RKSP_DATA_DIR`` | where the embedded store keeps its SQLite file | ``./rksp-data`` |
| ``RKSP_REDIS_URL`` | a Redis URL: sessions in Redis instead of SQLite | none |
| ``RKSP_API_KEYS`` | comma-separated API keys; none: no keys asked for | none |
| ``RKSP_WORKERS`` | planning worker processes of the embedded pool | 2 |
| ``RKSP_REPLAN_WORKERS`` | re-planning processes (every API replica has its own) | 2 |
| ``RKSP_PLANNING_NICE`` | niceness added to the planning workers (0-19) | 10 |
| ``RKSP_PLANNING_IDLE`` | planning workers under Linux's ``SCHED_IDLE`` policy (1/0) | 1 |
| ``RKSP_QUEUE_LIMIT`` | planning jobs waiting or running before 503 | 8 |
| ``RKSP_MAX_BUDGET_S`` | the largest ``time_budget_s`` a request gets (s) | 120 |
| ``RKSP_MAX_BODY_BYTES`` | the largest request body (bytes) | 20,000,000 |
| ``RKSP_SESSION_TTL_S`` | how long an untouched session is kept in Redis (s) | 86,400 |
| ``RKSP_REPLAN_BUDGET_S`` | the wall-time budget of one re-plan (s) | 2 |
| ``RKSP_WARM_NODE_COUNTS`` | whole-plan solvers (shooting intervals) a worker builds | 48,64,96 |

A planning worker builds the whole-plan solvers of ``RKSP_WARM_NODE_COUNTS``
(each of ``rksp.planner.npo.refine.NODE_COUNTS``, or ``none``) when it starts.
Re-plans are answered by their own processes, and latency decides there: the
planning workers of the embedded pool (plans, and the refinements that follow
re-plans) run ``RKSP_PLANNING_NICE`` steps nicer, so a re-plan gets a core when
the planners keep them all busy; and, with ``RKSP_PLANNING_IDLE`` (the default,
on Linux), under the ``SCHED_IDLE`` scheduling policy: a core only when no other
process wants it.  At niceness 10 alone the refinements that follow each round
of re-plans still took about a tenth of a core from the re-plans: the 4-vehicle
/replan p95 of ``bench.service --replan-only`` was 95-123 ms in three runs; idle,
76-94 ms in seven (with no refinements at all: 81 and 93 ms).  A plan runs as fast
as before wherever the machine has a core to spare, and waits where it has not: on
a machine shared with other busy processes, set ``RKSP_PLANNING_IDLE=0``, or the
plans' budgets may pass while they wait (the tests' servers do so).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from rksp.planner.npo.refine import NODE_COUNTS


class SettingsError(ValueError):
    """An ``RKSP_*`` variable has a value the service cannot use."""

    def __init__(self, variable: str, reason: str) -> None:
        super().__init__(f"{variable}: {reason}")
        self.variable = variable
        self.reason = reason


@dataclass(frozen=True)
class Settings:
    """What the service runs with (see the module docstring for each field's variable)."""

    data_dir: Path = Path("rksp-data")
    redis_url: str | None = None
    api_keys: frozenset[str] = field(default_factory=frozenset)
    workers: int = 2
    replan_workers: int = 2
    planning_nice: int = 10
    planning_idle: bool = True
    queue_limit: int = 8
    max_budget_s: float = 120.0
    max_body_bytes: int = 20_000_000
    session_ttl_s: float = 86_400.0
    replan_budget_s: float = 2.0
    warm_node_counts: tuple[int, ...] = (48, 64, 96)

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None) -> Settings:
        """The settings of ``env`` (default ``os.environ``); absent variables keep their
        defaults."""
        env = os.environ if env is None else env
        keys = env.get("RKSP_API_KEYS", "")
        return cls(
            data_dir=Path(env.get("RKSP_DATA_DIR", "rksp-data")),
            redis_url=env.get("RKSP_REDIS_URL") or None,
            api_keys=frozenset(k.strip() for k in keys.split(",") if k.strip()),
            workers=_integer(env, "RKSP_WORKERS", 2, 1, 64),
            replan_workers=_integer(env, "RKSP_REPLAN_WORKERS", 2, 1, 64),
            planning_nice=_integer(env, "RKSP_PLANNING_NICE", 10, 0, 19),
            planning_idle=_boolean(env, "RKSP_PLANNING_IDLE", True),
            queue_limit=_integer(env, "RKSP_QUEUE_LIMIT", 8, 1, 10_000),
            max_budget_s=_seconds(env, "RKSP_MAX_BUDGET_S", 120.0),
            max_body_bytes=_integer(env, "RKSP_MAX_BODY_BYTES", 20_000_000, 1_000, 10**9),
            session_ttl_s=_seconds(env, "RKSP_SESSION_TTL_S", 86_400.0),
            replan_budget_s=_seconds(env, "RKSP_REPLAN_BUDGET_S", 2.0),
            warm_node_counts=_node_counts(env, "RKSP_WARM_NODE_COUNTS", (48, 64, 96)),
        )


def _integer(env: Mapping[str, str], name: str, default: int, low: int, high: int) -> int:
    text = env.get(name)
    if text is None or not text.strip():
        return default
    try:
        value = int(text)
    except ValueError:
        raise SettingsError(name, f"must be an integer, got {text!r}") from None
    if not low <= value <= high:
        raise SettingsError(name, f"must be in [{low}, {high}], got {value}")
    return value


_TRUE, _FALSE = ("1", "true", "yes", "on"), ("0", "false", "no", "off")


def _boolean(env: Mapping[str, str], name: str, default: bool) -> bool:
    text = env.get(name)
    if text is None or not text.strip():
        return default
    word = text.strip().lower()
    if word not in _TRUE + _FALSE:
        raise SettingsError(name, f"must be one of {'/'.join(_TRUE + _FALSE)}, got {text!r}")
    return word in _TRUE


def _seconds(env: Mapping[str, str], name: str, default: float) -> float:
    text = env.get(name)
    if text is None or not text.strip():
        return default
    try:
        value = float(text)
    except ValueError:
        raise SettingsError(name, f"must be a number of seconds, got {text!r}") from None
    if not math.isfinite(value) or value <= 0.0:
        raise SettingsError(name, f"must be a positive finite number of seconds, got {text!r}")
    return value


def _node_counts(env: Mapping[str, str], name: str, default: tuple[int, ...]
                 ) -> tuple[int, ...]:
    text = env.get(name)
    if text is None or not text.strip():
        return default
    if text.strip().lower() == "none":
        return ()
    try:
        counts = tuple(int(part) for part in text.split(",") if part.strip())
    except ValueError:
        raise SettingsError(name, f"must be comma-separated integers or none, got {text!r}"
                            ) from None
    wrong = [n for n in counts if n not in NODE_COUNTS]
    if wrong:
        raise SettingsError(name, f"{wrong} not among the node counts plans use"
                            f" ({', '.join(map(str, NODE_COUNTS))})")
    return counts
