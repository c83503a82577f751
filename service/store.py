"""Plan sessions of the REST service: the record, its compact encoding, the store interface.

A vehicle's plan lives as a *session*: one :class:`PlanRecord` per plan version,
version 1 from ``/plan``, each re-plan the next.  A store keeps the latest
``keep_versions`` versions of every plan and hands out whole records; what a
record holds is everything a re-plan needs (the scenario, the options, the
cumulative obstacle updates and the current trajectory), so any API replica or
worker process can pick a session up.

Two stores implement :class:`SessionStore`: :class:`~rksp.service.store_sqlite.SQLiteStore`
(embedded, one file in the data directory, survives restarts) and
:class:`~rksp.service.store_redis.RedisStore` (shared by replicas); in both a plan
expires ``ttl_s`` after its last write.  :func:`open_store` picks one.

Encoding (:func:`encode`, :func:`decode`): a 4-byte magic ``RKS3``, the 4-byte
little-endian length of a zlib stream (level ``COMPRESSION_LEVEL``), the stream,
then raw bytes.  The arrays' float64 values (each array column-major, one after the
other) are split into byte planes by significance (byte shuffle); the stream holds a
4-byte header length, the JSON header (the scalar fields, waypoints, stats,
scenario, options, updates, and each array's shape) and the high planes (exponent
and leading mantissa bytes, which compress well); the low ``RAW_PLANES`` planes
(near-random mantissa bytes) follow uncompressed, so a re-plan's write does not
spend its time on bytes zlib cannot shrink.  Records of the earlier layouts are
still read: ``RKS2`` (five raw planes, not six) and ``RKS1`` (one stream of
everything).  Measured: see
``tests/service/test_store.py``, which bounds the size.  Arrays round-trip bit-exact.
"""

from __future__ import annotations

import dataclasses
import json
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from rksp.planner.core.trajectory import Trajectory, json_value

MAGIC = b"RKS3"
MAGIC_V2 = b"RKS2"          # five raw planes
MAGIC_V1 = b"RKS1"
#: zlib's fastest level: a re-plan writes a version before it answers, and level 6
#: took 1.7x as long for 1 % less (a 4,000-sample plan: 12 ms, 375 kB)
COMPRESSION_LEVEL = 1
#: the low byte planes (least significant mantissa bytes), stored as they are: zlib
#: takes 5 of its 6 ms on planes 0-4 for 4 % (planes 0-4 of a refined plan compress
#: to 0.96, 0.98, 0.96, 0.92, 0.82 of their size; planes 5-7 to 0.65, 0.31, 0.04), and
#: on a re-planned one plane 5 took 1.8 of the 3.1 ms left for 0.80 (planes 6-7: 0.31,
#: 0.03 in 1.0 ms)
RAW_PLANES = 6
#: raw planes by layout
_RAW = {MAGIC: RAW_PLANES, MAGIC_V2: 5}
_ARRAYS = ("t", "states", "controls", "velocity_water")
_COLUMNS = {"states": 12, "controls": 3, "velocity_water": 3}
DEFAULT_KEEP_VERSIONS = 20


@dataclass(frozen=True, eq=False)
class PlanRecord:
    """One version of a plan session.

    Attributes
    ----------
    plan_id : str
        The session's id (opaque to the store).
    owner : str
        Id of the API key that created it; ``""`` when keys are off.
    version : int
        1 for the plan, +1 per re-plan.
    status, refinement, message : str
        The plan's outcome (``PlanStatus``/``ReplanStatus`` value, ``RefineStatus``
        value, human-readable message).
    t : numpy.ndarray
        (N,) sample times, s.
    states : numpy.ndarray
        (N, 12) states (position m, attitude rad, body velocity over ground m/s,
        body rates rad/s).
    controls : numpy.ndarray
        (N, 3) rudder rad, elevator rad, thrust N (zero-order hold).
    velocity_water : numpy.ndarray or None
        (N, 3) body-frame velocity through the water, m/s; None in still water.
    waypoints : list of dict
        The plan's waypoints as JSON objects.
    stats : dict
        The plan's figures as JSON data.
    scenario : dict
        The raw scenario the vehicle posted.
    options : dict
        The request's planning options (seed, budget, objective ...).
    updates : list of dict
        The cumulative obstacle updates applied up to this version, as JSON.
    created_s, updated_s : float
        Epoch seconds the session was created and this version last written.

    Notes
    -----
    Arrays are coerced to float64 and their shapes checked.  Equality compares
    arrays bit-exact (shape and bytes), the other fields with ``==``; unhashable.
    """

    plan_id: str
    owner: str
    version: int
    status: str
    refinement: str
    message: str
    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    velocity_water: np.ndarray | None
    waypoints: list[dict[str, Any]] = field(default_factory=list)
    stats: dict[str, Any] = field(default_factory=dict)
    scenario: dict[str, Any] = field(default_factory=dict)
    options: dict[str, Any] = field(default_factory=dict)
    updates: list[dict[str, Any]] = field(default_factory=list)
    created_s: float = 0.0
    updated_s: float = 0.0

    def __post_init__(self) -> None:
        if type(self.version) is not int or self.version < 1:
            raise ValueError(f"version must be an int >= 1, got {self.version!r}")
        for name in _ARRAYS:
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, np.asarray(value, dtype=np.float64))
        n = self.t.shape[0] if self.t.ndim == 1 else -1
        if n < 0:
            raise ValueError(f"t must be (N,), got shape {self.t.shape}")
        for name, cols in _COLUMNS.items():
            value = getattr(self, name)
            if value is not None and value.shape != (n, cols):
                raise ValueError(f"{name} must be ({n}, {cols}), got shape {value.shape}")

    @property
    def trajectory(self) -> Trajectory:
        """The plan's trajectory (the record's arrays, not copies)."""
        return Trajectory(self.t, self.states, self.controls, self.velocity_water)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PlanRecord):
            return NotImplemented
        for f in dataclasses.fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if f.name in _ARRAYS:
                if (a is None) != (b is None):
                    return False
                if a is not None and (a.shape != b.shape or a.tobytes() != b.tobytes()):
                    return False
            elif a != b:
                return False
        return True


def _planes(arrays: list[np.ndarray]) -> np.ndarray:
    """The arrays' float64 values, each column-major, one after the other, as 8 byte
    planes (8, n): plane k holds byte k (little-endian) of every value."""
    flat = np.concatenate([np.asarray(a.ravel(order="F"), dtype="<f8") for a in arrays]
                          or [np.zeros(0)])
    return flat.view(np.uint8).reshape(-1, 8).T


def _arrays(planes: np.ndarray, shapes: list[tuple[int, ...]]) -> list[np.ndarray]:
    flat = np.ascontiguousarray(planes.T).view("<f8").reshape(-1)
    out, offset = [], 0
    for shape in shapes:
        count = int(np.prod(shape))
        out.append(np.ascontiguousarray(flat[offset:offset + count].reshape(shape, order="F"),
                                        dtype=np.float64))
        offset += count
    return out


def encode(record: PlanRecord) -> bytes:
    """The record as compact bytes (see the module docstring for the layout).

    Parameters
    ----------
    record : PlanRecord
        The record; its dict and list fields must be JSON data (numpy values and
        dataclasses are converted with ``json_value``).

    Returns
    -------
    bytes
        About 100 bytes per trajectory sample (2 MB for 20,000 samples).
    """
    header: dict[str, Any] = {}
    arrays: list[np.ndarray] = []
    shapes: dict[str, list[int] | None] = {}
    for f in dataclasses.fields(record):
        value = getattr(record, f.name)
        if f.name in _ARRAYS:
            shapes[f.name] = None if value is None else list(value.shape)
            if value is not None:
                arrays.append(value)
        else:
            header[f.name] = value
    header["arrays"] = shapes
    text = json.dumps(header, separators=(",", ":"), default=json_value).encode()
    return _packed(text, _planes(arrays), MAGIC)


def _packed(text: bytes, planes: np.ndarray, magic: bytes) -> bytes:
    """The header ``text`` and the byte ``planes`` (8, n) in the layout of ``magic``."""
    raw = _RAW[magic]
    packed = zlib.compress(b"".join([struct.pack("<I", len(text)), text,
                                     planes[raw:].tobytes()]), COMPRESSION_LEVEL)
    return b"".join([magic, struct.pack("<I", len(packed)), packed, planes[:raw].tobytes()])


def decode(blob: bytes) -> PlanRecord:
    """The record :func:`encode` gave ``blob`` (or the earlier ``RKS2`` or ``RKS1``
    layout gave it).

    Raises
    ------
    ValueError
        When ``blob`` is not an encoded record.
    """
    if blob[:4] not in (MAGIC, MAGIC_V2, MAGIC_V1):
        raise ValueError("not an encoded plan record (bad magic)")
    try:
        if blob[:4] == MAGIC_V1:
            return _decode_v1(blob)
        raw = _RAW[blob[:4]]
        (size,) = struct.unpack_from("<I", blob, 4)
        payload = zlib.decompress(blob[8:8 + size])
        low = np.frombuffer(blob, dtype=np.uint8, offset=8 + size)
        (length,) = struct.unpack_from("<I", payload)
        header = json.loads(payload[4:4 + length])
        high = np.frombuffer(payload, dtype=np.uint8, offset=4 + length)
        shapes = header.pop("arrays")
        present = [name for name in _ARRAYS if shapes[name] is not None]
        count = sum(int(np.prod(shapes[name])) for name in present)
        if low.size != raw * count or high.size != (8 - raw) * count:
            raise ValueError("truncated arrays")
        planes = np.vstack([low.reshape(raw, count), high.reshape(8 - raw, count)])
        values = _arrays(planes, [tuple(shapes[name]) for name in present])
        header.update(dict.fromkeys(_ARRAYS))
        header.update(zip(present, values, strict=True))
        return PlanRecord(**header)
    except (zlib.error, struct.error, KeyError, TypeError) as exc:
        raise ValueError(f"corrupt plan record: {exc}") from exc


def _decode_v1(blob: bytes) -> PlanRecord:
    """The ``RKS1`` layout: one zlib stream of the header and all byte planes, array by
    array (what stores written before ``RKS2`` hold)."""
    payload = zlib.decompress(blob[4:])
    (size,) = struct.unpack_from("<I", payload)
    header = json.loads(payload[4:4 + size])
    shapes = header.pop("arrays")
    offset = 4 + size
    for name in _ARRAYS:
        shape = shapes[name]
        if shape is None:
            header[name] = None
            continue
        count = int(np.prod(shape))
        if offset + 8 * count > len(payload):
            raise ValueError(f"truncated array {name}")
        planes = np.frombuffer(payload, dtype=np.uint8, count=8 * count,
                               offset=offset).reshape(8, count)
        header[name] = _arrays(planes, [tuple(shape)])[0]
        offset += 8 * count
    return PlanRecord(**header)


@runtime_checkable
class SessionStore(Protocol):
    """Where plan sessions live: every version of a plan, bounded by ``keep_versions``.

    Versions of a plan are contiguous: ``create`` stores version 1 (or whatever the
    record says), each successful :meth:`compare_and_set` the next; when that
    leaves more than ``keep_versions`` versions, the oldest are dropped.  Methods
    are safe to call from several threads; writes are atomic across processes
    (SQLite) or replicas (Redis).  A record whose ``plan_id`` or ``version`` does
    not match the call is misuse: ``ValueError``.
    """

    def create(self, record: PlanRecord) -> None:
        """Store a new plan session; ``ValueError`` if ``record.plan_id`` exists."""

    def get(self, plan_id: str, version: int | None = None) -> PlanRecord | None:
        """Version ``version`` of a plan (None: the latest); None when unknown,
        expired, or dropped."""

    def latest_version(self, plan_id: str) -> int | None:
        """The plan's latest version; None when unknown or expired."""

    def compare_and_set(self, plan_id: str, expected_version: int,
                        record: PlanRecord) -> bool:
        """Store ``record`` (version ``expected_version + 1``) as the new latest
        version if the latest is still ``expected_version``; False otherwise (also
        for unknown plans).  Of concurrent callers with the same expected version,
        exactly one wins."""

    def update_latest(self, plan_id: str, version: int, record: PlanRecord) -> bool:
        """Replace version ``version`` (``record.version`` must equal it) in place
        if it is still the latest: the anytime refinement of the same version.
        False when a newer version exists or the plan is unknown: a refinement
        that lands after a re-plan is discarded.  Writers of the same version: the
        last one wins."""

    def delete(self, plan_id: str) -> bool:
        """Remove every version of the plan; True if there was one."""

    def ping(self) -> bool:
        """True when the backend answers; never raises."""

    def close(self) -> None:
        """Release connections; the store is unusable afterwards."""


def check_record(plan_id: str, version: int, record: PlanRecord) -> None:
    """``ValueError`` unless ``record`` is version ``version`` of plan ``plan_id``."""
    if record.plan_id != plan_id or record.version != version:
        raise ValueError(f"record is {record.plan_id!r} v{record.version}, "
                         f"expected {plan_id!r} v{version}")


def open_store(data_dir: Path, redis_url: str | None, ttl_s: float,
               keep_versions: int = DEFAULT_KEEP_VERSIONS, auto_checkpoint: bool = True,
               checkpoint_every_s: float | None = None) -> SessionStore:
    """The service's session store.

    Parameters
    ----------
    data_dir : pathlib.Path
        Directory of the embedded store's file ``sessions.sqlite3`` (created if
        missing); unused with Redis.
    redis_url : str or None
        ``redis://host:port/db`` for the shared store; None for the embedded one.
    ttl_s : float
        Seconds a plan lives after its last write (both stores), > 0.
    keep_versions : int
        Versions kept per plan.
    auto_checkpoint, checkpoint_every_s
        The embedded store's checkpoints (:class:`rksp.service.store_sqlite.SQLiteStore`);
        unused with Redis.
    """
    if redis_url:
        from rksp.service.store_redis import RedisStore
        return RedisStore(redis_url, ttl_s, keep_versions=keep_versions)
    from rksp.service.store_sqlite import SQLiteStore
    data_dir.mkdir(parents=True, exist_ok=True)
    return SQLiteStore(data_dir / "sessions.sqlite3", keep_versions=keep_versions,
                       ttl_s=ttl_s, auto_checkpoint=auto_checkpoint,
                       checkpoint_every_s=checkpoint_every_s)
