"""The shared session store: plan sessions in Redis, for several API replicas.

One Redis hash per plan, ``{prefix}plan:{plan_id}``: field ``latest`` holds the
latest version number, field ``v:{n}`` version ``n``'s
:func:`rksp.service.store.encode` bytes.  One key per plan makes every write's
TTL refresh cover the whole plan (an expired plan disappears with all its
versions) and keeps a plan in one Redis Cluster slot.

Every write is one Lua script, so it runs atomically on the server: a
compare-and-set reads ``latest``, writes the new version, drops the surplus old
ones and refreshes the TTL with no other command in between, whichever replica
sends it.  Reads do not refresh the TTL: a plan lives ``ttl_s`` after its last
write.
"""

from __future__ import annotations

from typing import Any

import redis

from rksp.service.store import (
    DEFAULT_KEEP_VERSIONS,
    PlanRecord,
    check_record,
    decode,
    encode,
)

# KEYS[1] plan hash; ARGV: version, blob, ttl ms.  1 stored, 0 the plan exists.
_CREATE = """
if redis.call('EXISTS', KEYS[1]) == 1 then return 0 end
redis.call('HSET', KEYS[1], 'latest', ARGV[1], 'v:' .. ARGV[1], ARGV[2])
redis.call('PEXPIRE', KEYS[1], ARGV[3])
return 1
"""

# KEYS[1] plan hash; ARGV: expected version, blob, keep versions, ttl ms.
_COMPARE_AND_SET = """
local latest = redis.call('HGET', KEYS[1], 'latest')
if not latest or tonumber(latest) ~= tonumber(ARGV[1]) then return 0 end
local v = tonumber(ARGV[1]) + 1
redis.call('HSET', KEYS[1], 'latest', v, 'v:' .. v, ARGV[2])
local old = v - tonumber(ARGV[3])
while old >= 1 and redis.call('HDEL', KEYS[1], 'v:' .. old) == 1 do old = old - 1 end
redis.call('PEXPIRE', KEYS[1], ARGV[4])
return 1
"""

# KEYS[1] plan hash; ARGV: version, blob, ttl ms.
_UPDATE_LATEST = """
local latest = redis.call('HGET', KEYS[1], 'latest')
if not latest or tonumber(latest) ~= tonumber(ARGV[1]) then return 0 end
redis.call('HSET', KEYS[1], 'v:' .. ARGV[1], ARGV[2])
redis.call('PEXPIRE', KEYS[1], ARGV[3])
return 1
"""

# KEYS[1] plan hash.  The latest version's blob, or nil.
_GET_LATEST = """
local latest = redis.call('HGET', KEYS[1], 'latest')
if not latest then return false end
return redis.call('HGET', KEYS[1], 'v:' .. latest)
"""


class RedisStore:
    """Plan sessions in Redis (see the module docstring).

    Parameters
    ----------
    url : str
        ``redis://host:port/db`` (any URL redis-py's ``Redis.from_url`` takes).
    ttl_s : float
        Seconds a plan lives after its last write, > 0 (millisecond resolution).
    prefix : str
        Prefix of every key, so several services can share a database.
    keep_versions : int
        Versions kept per plan (>= 1); older ones are dropped by the
        compare-and-set that makes them surplus.
    socket_timeout_s : float
        Timeout of a connection attempt and of a command, s.
    """

    def __init__(self, url: str, ttl_s: float, prefix: str = "rksp:",
                 keep_versions: int = DEFAULT_KEEP_VERSIONS,
                 socket_timeout_s: float = 5.0) -> None:
        if ttl_s <= 0:
            raise ValueError(f"ttl_s must be > 0, got {ttl_s}")
        if keep_versions < 1:
            raise ValueError(f"keep_versions must be >= 1, got {keep_versions}")
        self.ttl_s = ttl_s
        self.prefix = prefix
        self.keep_versions = keep_versions
        self._ttl_ms = max(1, round(ttl_s * 1000))
        self._redis: Any = redis.Redis.from_url(
            url, socket_timeout=socket_timeout_s, socket_connect_timeout=socket_timeout_s)
        self._create = self._redis.register_script(_CREATE)
        self._compare_and_set = self._redis.register_script(_COMPARE_AND_SET)
        self._update_latest = self._redis.register_script(_UPDATE_LATEST)
        self._get_latest = self._redis.register_script(_GET_LATEST)

    def key(self, plan_id: str) -> str:
        """The Redis key of a plan's hash."""
        return f"{self.prefix}plan:{plan_id}"

    def create(self, record: PlanRecord) -> None:
        """Store a new plan session; ``ValueError`` if its id exists."""
        stored = self._create(keys=[self.key(record.plan_id)],
                              args=[record.version, encode(record), self._ttl_ms])
        if not stored:
            raise ValueError(f"plan {record.plan_id!r} exists")

    def get(self, plan_id: str, version: int | None = None) -> PlanRecord | None:
        """Version ``version`` of a plan (None: the latest); None when unknown,
        expired or dropped."""
        if version is None:
            blob = self._get_latest(keys=[self.key(plan_id)])
        else:
            blob = self._redis.hget(self.key(plan_id), f"v:{int(version)}")
        return None if blob is None else decode(blob)

    def latest_version(self, plan_id: str) -> int | None:
        """The plan's latest version; None when unknown or expired."""
        latest = self._redis.hget(self.key(plan_id), "latest")
        return None if latest is None else int(latest)

    def compare_and_set(self, plan_id: str, expected_version: int,
                        record: PlanRecord) -> bool:
        """Store ``record`` as version ``expected_version + 1`` if the latest is still
        ``expected_version``, dropping versions beyond ``keep_versions``."""
        check_record(plan_id, expected_version + 1, record)
        return bool(self._compare_and_set(
            keys=[self.key(plan_id)],
            args=[expected_version, encode(record), self.keep_versions, self._ttl_ms]))

    def update_latest(self, plan_id: str, version: int, record: PlanRecord) -> bool:
        """Replace version ``version`` in place if it is still the latest (see
        :class:`~rksp.service.store.SessionStore`)."""
        check_record(plan_id, version, record)
        return bool(self._update_latest(keys=[self.key(plan_id)],
                                        args=[version, encode(record), self._ttl_ms]))

    def delete(self, plan_id: str) -> bool:
        """Remove every version of the plan; True if there was one."""
        return bool(self._redis.delete(self.key(plan_id)))

    def ping(self) -> bool:
        """True when Redis answers."""
        try:
            return bool(self._redis.ping())
        except (redis.RedisError, OSError):
            return False

    def close(self) -> None:
        """Close the client's connections."""
        self._redis.close()
