"""The embedded session store: one SQLite file in the service's data directory.

One table ``plans (plan_id, version, blob, owner, updated)`` keyed by
``(plan_id, version)``; ``blob`` is :func:`rksp.service.store.encode`'s bytes,
``owner`` the record's owner, ``updated`` the epoch second (store clock) of the
plan's last write.  Every write of a plan sets ``updated`` on all its rows, so a
plan expires as a whole (``ttl_s`` after its last write, like the Redis store's
keys) and the purge is one indexed delete.

Concurrency: the file is in WAL mode (readers never block the writer) and every
write is one ``BEGIN IMMEDIATE`` transaction, which takes the database's write
lock before it reads the latest version: two processes or connections that
compare-and-set the same expected version are serialised and the second sees the
first's version.  Within a process the store holds one connection behind a lock
(records are encoded and decoded outside it).  ``synchronous=NORMAL``: a
committed write survives a crash of the process, the last ones may be lost on a
power cut.

Checkpoints: SQLite copies the write-ahead log into the database file on the
commit that takes the log past 1,000 pages, about every tenth re-plan, which
then took 17-19 ms instead of 4-5.  The service's re-planning processes open
the store with ``auto_checkpoint=False`` and leave that copy to the other
processes' commits and to the API process, whose store checkpoints every
``checkpoint_every_s`` in a thread of its own (a passive checkpoint: it
neither waits for nor blocks a writer).
"""

from __future__ import annotations

import sqlite3
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from rksp.service.store import (
    DEFAULT_KEEP_VERSIONS,
    PlanRecord,
    check_record,
    decode,
    encode,
)

_T = TypeVar("_T")

_SCHEMA = (
    "CREATE TABLE IF NOT EXISTS plans ("
    " plan_id TEXT NOT NULL, version INTEGER NOT NULL, blob BLOB NOT NULL,"
    " owner TEXT NOT NULL, updated REAL NOT NULL, PRIMARY KEY (plan_id, version))",
    "CREATE INDEX IF NOT EXISTS plans_updated ON plans (updated)",
)
_LATEST = "SELECT MAX(version) FROM plans WHERE plan_id = ? AND updated >= ?"


class SQLiteStore:
    """Plan sessions in one SQLite file (see the module docstring).

    Parameters
    ----------
    path : pathlib.Path or str
        The database file; created with its table if missing.
    keep_versions : int
        Versions kept per plan (>= 1); older ones are deleted by the write that
        makes them surplus.
    ttl_s : float or None
        Seconds a plan lives after its last write; None: forever.  Expired plans
        read as absent and are purged by the next :meth:`create`.
    timeout_s : float
        How long a write waits for another process's write lock, s.
    auto_checkpoint : bool
        Checkpoint on this connection's commits (SQLite's default); False leaves it to
        other connections (see the module docstring).
    checkpoint_every_s : float or None
        Also checkpoint this often (s) in a thread of this store's, on a connection
        of its own, until :meth:`close`.
    """

    def __init__(self, path: Path | str, keep_versions: int = DEFAULT_KEEP_VERSIONS,
                 ttl_s: float | None = None, timeout_s: float = 30.0,
                 auto_checkpoint: bool = True,
                 checkpoint_every_s: float | None = None) -> None:
        if keep_versions < 1:
            raise ValueError(f"keep_versions must be >= 1, got {keep_versions}")
        if ttl_s is not None and ttl_s <= 0:
            raise ValueError(f"ttl_s must be > 0 or None, got {ttl_s}")
        self.path = Path(path)
        self.keep_versions = keep_versions
        self.ttl_s = ttl_s
        self._lock = threading.Lock()
        self._db = sqlite3.connect(self.path, timeout=timeout_s, isolation_level=None,
                                   check_same_thread=False)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        for statement in _SCHEMA:
            self._db.execute(statement)
        if not auto_checkpoint:
            self._db.execute("PRAGMA wal_autocheckpoint=0")
        self._closing = threading.Event()
        self._checkpoints: threading.Thread | None = None
        if checkpoint_every_s is not None:
            self._checkpoints = threading.Thread(
                target=self._checkpoint_every, args=(checkpoint_every_s,),
                name="rksp-wal-checkpoint", daemon=True)
            self._checkpoints.start()

    def _checkpoint_every(self, every_s: float) -> None:
        db = sqlite3.connect(self.path, timeout=1.0, isolation_level=None,
                             check_same_thread=False)
        try:
            while not self._closing.wait(every_s):
                try:
                    db.execute("PRAGMA wal_checkpoint(PASSIVE)").fetchone()
                except sqlite3.Error:
                    continue            # busy or gone for a moment: the next round
        finally:
            db.close()

    def _cutoff(self, now: float) -> float:
        """Rows written before this epoch second are expired."""
        return float("-inf") if self.ttl_s is None else now - self.ttl_s

    def _write(self, body: Callable[[sqlite3.Connection, float], _T]) -> _T:
        """Run ``body(connection, now)`` in one ``BEGIN IMMEDIATE`` transaction."""
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                result = body(self._db, time.time())
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            self._db.execute("COMMIT")
            return result

    def _touch(self, db: sqlite3.Connection, plan_id: str, now: float) -> None:
        """Mark every row of the plan written now (see the module docstring)."""
        db.execute("UPDATE plans SET updated = ? WHERE plan_id = ?", (now, plan_id))

    def create(self, record: PlanRecord) -> None:
        """Store a new plan session; ``ValueError`` if its id exists (and is live)."""
        blob = encode(record)

        def body(db: sqlite3.Connection, now: float) -> None:
            if self.ttl_s is not None:
                db.execute("DELETE FROM plans WHERE updated < ?", (self._cutoff(now),))
            if db.execute("SELECT 1 FROM plans WHERE plan_id = ? LIMIT 1",
                          (record.plan_id,)).fetchone():
                raise ValueError(f"plan {record.plan_id!r} exists")
            db.execute("INSERT INTO plans VALUES (?, ?, ?, ?, ?)",
                       (record.plan_id, record.version, blob, record.owner, now))

        self._write(body)

    def get(self, plan_id: str, version: int | None = None) -> PlanRecord | None:
        """Version ``version`` of a plan (None: the latest); None when unknown,
        expired or dropped."""
        cutoff = self._cutoff(time.time())
        with self._lock:
            if version is None:
                row = self._db.execute(
                    "SELECT blob FROM plans WHERE plan_id = ? AND updated >= ?"
                    " ORDER BY version DESC LIMIT 1", (plan_id, cutoff)).fetchone()
            else:
                row = self._db.execute(
                    "SELECT blob FROM plans WHERE plan_id = ? AND version = ?"
                    " AND updated >= ?", (plan_id, version, cutoff)).fetchone()
        return None if row is None else decode(row[0])

    def latest_version(self, plan_id: str) -> int | None:
        """The plan's latest version; None when unknown or expired."""
        cutoff = self._cutoff(time.time())
        with self._lock:
            row = self._db.execute(_LATEST, (plan_id, cutoff)).fetchone()
        return None if row[0] is None else int(row[0])

    def compare_and_set(self, plan_id: str, expected_version: int,
                        record: PlanRecord) -> bool:
        """Store ``record`` as version ``expected_version + 1`` if the latest is still
        ``expected_version``, dropping versions beyond ``keep_versions``."""
        check_record(plan_id, expected_version + 1, record)
        blob = encode(record)

        def body(db: sqlite3.Connection, now: float) -> bool:
            (latest,) = db.execute(_LATEST, (plan_id, self._cutoff(now))).fetchone()
            if latest != expected_version:
                return False
            db.execute("INSERT INTO plans VALUES (?, ?, ?, ?, ?)",
                       (plan_id, record.version, blob, record.owner, now))
            db.execute("DELETE FROM plans WHERE plan_id = ? AND version <= ?",
                       (plan_id, record.version - self.keep_versions))
            self._touch(db, plan_id, now)
            return True

        return self._write(body)

    def update_latest(self, plan_id: str, version: int, record: PlanRecord) -> bool:
        """Replace version ``version`` in place if it is still the latest (see
        :class:`~rksp.service.store.SessionStore`)."""
        check_record(plan_id, version, record)
        blob = encode(record)

        def body(db: sqlite3.Connection, now: float) -> bool:
            (latest,) = db.execute(_LATEST, (plan_id, self._cutoff(now))).fetchone()
            if latest != version:
                return False
            db.execute("UPDATE plans SET blob = ?, owner = ? WHERE plan_id = ?"
                       " AND version = ?", (blob, record.owner, plan_id, version))
            self._touch(db, plan_id, now)
            return True

        return self._write(body)

    def delete(self, plan_id: str) -> bool:
        """Remove every version of the plan; True if a live one was there."""

        def body(db: sqlite3.Connection, now: float) -> bool:
            (latest,) = db.execute(_LATEST, (plan_id, self._cutoff(now))).fetchone()
            db.execute("DELETE FROM plans WHERE plan_id = ?", (plan_id,))
            return latest is not None

        return self._write(body)

    def ping(self) -> bool:
        """True when the database file answers a query."""
        try:
            with self._lock:
                self._db.execute("SELECT 1").fetchone()
        except sqlite3.Error:
            return False
        return True

    def close(self) -> None:
        """Close the connection (and stop the checkpoint thread)."""
        self._closing.set()
        if self._checkpoints is not None:
            self._checkpoints.join(timeout=5.0)
        with self._lock:
            self._db.close()
