"""Session stores: the record's encoding, and both stores against one contract (the
Redis store on database 13 of the local server, flushed before and after each test)."""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import struct
import threading
import time
import zlib
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import redis

from rksp.planner.core.trajectory import json_value
from rksp.service.store import PlanRecord, SessionStore, decode, encode, open_store
from rksp.service.store_redis import RedisStore
from rksp.service.store_sqlite import SQLiteStore

REDIS_URL = "redis://127.0.0.1:6379/13"
StoreFactory = Callable[..., SessionStore]


def trajectory(n: int, seed: int = 0) -> tuple[np.ndarray, ...]:
    """A smooth, full-precision trajectory of ``n`` samples at 0.1 s (like a plan's)."""
    t = 0.1 * np.arange(n)
    noise = 1e-5 * np.random.default_rng(seed).standard_normal(n)
    yaw = np.cumsum(0.002 * np.sin(t / 37.0) + noise)
    u = 1.54 + 0.05 * np.sin(t / 53.0)
    x, y = np.cumsum(0.1 * u * np.cos(yaw)), np.cumsum(0.1 * u * np.sin(yaw))
    z = 10.0 + 2.0 * np.sin(t / 90.0)
    small = 1e-3 * np.sin(np.outer(t, [0.11, 0.07, 0.05, 0.13, 0.17, 0.19, 0.23]))
    states = np.column_stack([x, y, z, small[:, 0], small[:, 1], yaw, u, small[:, 2],
                              small[:, 3], small[:, 4], small[:, 5], np.gradient(yaw, t)])
    controls = np.column_stack([0.1 * np.sin(t / 11.0), small[:, 6], 10.0 + u])
    water = states[:, 6:9] + np.array([0.2, -0.1, 0.0])
    return t, states, controls, water


def record(plan_id: str = "p1", version: int = 1, n: int = 50, water: bool = True,
           message: str = "", owner: str = "key-1") -> PlanRecord:
    t, states, controls, velocity_water = trajectory(n, seed=version)
    return PlanRecord(
        plan_id, owner, version, "EXACT", "REFINED", message, t, states, controls,
        velocity_water if water else None,
        waypoints=[{"position": [30.0, 30.0, 10.0], "yaw": 0.785398, "t": 0.0}],
        stats={"rkp": {"seed": 3, "vertices": 65}, "energy_j": 1.5e4, "none": None},
        scenario={"name": "open-water", "obstacles": [{"kind": "sphere", "r": 5.0}]},
        options={"seed": 3, "time_budget_s": 30.0, "objective": "cruise"},
        updates=[{"id": f"o{k}", "position": [1.0, 2.0, 3.0]} for k in range(version - 1)],
        created_s=1.7e9, updated_s=1.7e9 + version)


@pytest.fixture
def redis_db() -> Iterator[str]:
    """The Redis test database's URL; that database (only it) flushed before and after."""
    with redis.Redis.from_url(REDIS_URL, socket_connect_timeout=1) as client:
        try:
            client.flushdb()
        except (redis.RedisError, OSError) as err:
            # a real Redis is part of the test environment (CI runs beside one): fail, never skip
            pytest.fail(f"no Redis server at {REDIS_URL} ({err}); start one to run the suite")
        yield REDIS_URL
        client.flushdb()


@pytest.fixture(params=["sqlite", "redis"])
def make_store(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[StoreFactory]:
    """Opens stores of one kind (kwargs to its constructor); closes them after."""
    opened: list[SessionStore] = []
    url = request.getfixturevalue("redis_db") if request.param == "redis" else ""

    def factory(**kwargs: Any) -> SessionStore:
        opened.append(RedisStore(url, kwargs.pop("ttl_s", 60.0), **kwargs) if url
                      else SQLiteStore(tmp_path / "sessions.sqlite3", **kwargs))
        return opened[-1]

    yield factory
    for store in opened:
        store.close()


def test_create_get_latest(make_store: StoreFactory) -> None:
    store, rec = make_store(), record()
    store.create(rec)
    assert isinstance(store, SessionStore) and store.ping()
    assert store.get("p1") == rec and store.get("p1", 1) == rec
    assert store.latest_version("p1") == 1
    with pytest.raises(ValueError, match="exists"):
        store.create(record(message="again"))
    assert store.get("p1") == rec


def test_unknown_ids_and_versions_give_none(make_store: StoreFactory) -> None:
    store = make_store()
    store.create(record())
    assert store.get("nope") is None and store.get("nope", 1) is None
    assert store.get("p1", 2) is None and store.latest_version("nope") is None
    assert not store.compare_and_set("nope", 1, record("nope", 2))
    assert not store.update_latest("nope", 1, record("nope", 1))
    assert not store.delete("nope")


def test_versions_kept_and_oldest_dropped(make_store: StoreFactory) -> None:
    store = make_store(keep_versions=3)
    store.create(record())
    for v in range(2, 6):
        assert store.compare_and_set("p1", v - 1, record(version=v))
    assert store.latest_version("p1") == 5
    assert store.get("p1", 1) is None and store.get("p1", 2) is None
    assert [store.get("p1", v) == record(version=v) for v in (3, 4, 5)] == [True] * 3
    assert store.get("p1") == record(version=5)


def test_compare_and_set_winner_and_loser(make_store: StoreFactory) -> None:
    store = make_store()
    store.create(record())
    assert store.compare_and_set("p1", 1, record(version=2, message="winner"))
    assert not store.compare_and_set("p1", 1, record(version=2, message="loser"))
    assert store.get("p1") == record(version=2, message="winner")
    for wrong in (record(version=4), record("other", 3)):
        with pytest.raises(ValueError):
            store.compare_and_set("p1", 2, wrong)
    assert store.latest_version("p1") == 2


def test_concurrent_compare_and_set_from_8_threads(make_store: StoreFactory) -> None:
    store = make_store()
    store.create(record())
    barrier = threading.Barrier(8)

    def attempt(k: int) -> bool:
        candidate = record(version=2, message=f"thread {k}")
        barrier.wait()
        return store.compare_and_set("p1", 1, candidate)

    with ThreadPoolExecutor(8) as pool:
        results = list(pool.map(attempt, range(8)))
    assert sum(results) == 1
    latest = store.get("p1")
    assert latest is not None and latest.message == f"thread {results.index(True)}"
    assert store.latest_version("p1") == 2


def test_update_latest_replaces_only_the_latest(make_store: StoreFactory) -> None:
    store = make_store()
    store.create(record(message="rough"))
    assert store.update_latest("p1", 1, record(message="refined"))
    assert store.get("p1", 1) == record(message="refined")
    assert store.latest_version("p1") == 1
    with pytest.raises(ValueError):
        store.update_latest("p1", 1, record(version=2))
    assert store.compare_and_set("p1", 1, record(version=2))
    assert not store.update_latest("p1", 1, record(message="late refinement"))
    assert store.get("p1", 1) == record(message="refined")
    assert store.update_latest("p1", 2, record(version=2, message="refined 2"))
    assert store.get("p1") == record(version=2, message="refined 2")


def test_delete_removes_every_version(make_store: StoreFactory) -> None:
    store = make_store()
    store.create(record())
    store.create(record("p2"))
    assert store.compare_and_set("p1", 1, record(version=2))
    assert store.delete("p1") and not store.delete("p1")
    assert store.get("p1") is None and store.get("p1", 1) is None
    assert store.latest_version("p1") is None and store.get("p2") == record("p2")
    store.create(record())   # the id is free again
    assert store.latest_version("p1") == 1


@pytest.mark.parametrize("water", [True, False])
def test_encode_decode_round_trip_is_bit_exact(water: bool) -> None:
    rec = record(version=3, n=997, water=water)
    back = decode(encode(rec))
    assert back == rec                       # every field, the arrays bit-exact
    for name in ("t", "states", "controls") + (("velocity_water",) if water else ()):
        array = getattr(back, name)
        assert np.array_equal(array, getattr(rec, name))
        assert array.dtype == np.float64 and array.flags.c_contiguous
    assert water or back.velocity_water is None


def test_round_trip_keeps_special_values_and_records_check_their_fields() -> None:
    rec = record(n=4)
    states = rec.states.copy()
    states[0, :4] = [np.nan, np.inf, -0.0, 5e-324]
    special = dataclasses.replace(rec, states=states)
    assert decode(encode(special)) == special
    empty = dataclasses.replace(rec, t=np.zeros(0), states=np.zeros((0, 12)),
                                controls=np.zeros((0, 3)), velocity_water=None)
    assert decode(encode(empty)) == empty
    for wrong in ({"states": np.zeros((4, 11))}, {"velocity_water": np.zeros((3, 3))},
                  {"t": np.zeros((4, 1))}, {"version": 0}):
        with pytest.raises(ValueError, match=next(iter(wrong))):
            dataclasses.replace(rec, **wrong)
    blob = encode(rec)
    for bad in (b"", b"junk", blob[:4] + b"not zlib", blob[:-20]):
        with pytest.raises(ValueError):
            decode(bad)


def test_20000_sample_plan_encodes_well_under_its_json() -> None:
    rec = record(n=20_000)
    blob = encode(rec)
    json_text = len(json.dumps(json_value(rec.trajectory)))   # the shared format's samples
    raw = 8 * 20_000 * (1 + 12 + 3 + 3)
    assert len(blob) < 0.25 * json_text       # measured: 0.22 (JSON text 10.5 MB)
    assert len(blob) < 0.8 * raw              # measured: 0.76 of raw float64's 3.04 MB
    assert len(blob) < 2.5e6                  # measured: 2.31 MB, 116 B a sample
    assert decode(blob) == rec


def _v1_blob(rec: PlanRecord) -> bytes:
    """``rec`` in the earlier RKS1 layout: one zlib stream of the header and each array's
    byte planes in turn."""
    header: dict[str, Any] = {}
    arrays, shapes = [], {}
    for f in dataclasses.fields(rec):
        value = getattr(rec, f.name)
        if f.name in ("t", "states", "controls", "velocity_water"):
            shapes[f.name] = None if value is None else list(value.shape)
            if value is not None:
                flat = np.asarray(value.ravel(order="F"), dtype="<f8")
                arrays.append(flat.view(np.uint8).reshape(-1, 8).T.tobytes())
        else:
            header[f.name] = value
    header["arrays"] = shapes
    text = json.dumps(header, separators=(",", ":"), default=json_value).encode()
    return b"RKS1" + zlib.compress(b"".join([struct.pack("<I", len(text)), text, *arrays]))


def _v2_blob(rec: PlanRecord) -> bytes:
    """``rec`` in the earlier RKS2 layout: as RKS3, with five raw byte planes, not six."""
    blob = encode(rec)
    (size,) = struct.unpack_from("<I", blob, 4)
    payload = zlib.decompress(blob[8:8 + size])
    (length,) = struct.unpack_from("<I", payload)
    count = (len(blob) - 8 - size) // 6
    planes = np.vstack([np.frombuffer(blob, np.uint8, offset=8 + size).reshape(6, count),
                        np.frombuffer(payload, np.uint8, offset=4 + length).reshape(2, count)])
    packed = zlib.compress(payload[:4 + length] + planes[5:].tobytes())
    return b"RKS2" + struct.pack("<I", len(packed)) + packed + planes[:5].tobytes()


@pytest.mark.parametrize("water", [True, False])
def test_records_of_the_earlier_layouts_are_still_read(water: bool) -> None:
    rec = record(n=500, water=water)
    assert decode(_v1_blob(rec)) == rec
    assert decode(_v2_blob(rec)) == rec
    assert encode(rec)[:4] == b"RKS3" and decode(encode(rec)) == rec


def test_a_truncated_record_is_refused() -> None:
    blob = encode(record(n=500))
    with pytest.raises(ValueError, match=r"truncated|corrupt"):
        decode(blob[:-8])


def test_sqlite_plans_survive_close_and_reopen(tmp_path: Path) -> None:
    store = SQLiteStore(tmp_path / "s.sqlite3")
    store.create(record())
    assert store.compare_and_set("p1", 1, record(version=2))
    store.close()
    store = SQLiteStore(tmp_path / "s.sqlite3")
    assert store.latest_version("p1") == 2 and store.get("p1") == record(version=2)
    assert store.get("p1", 1) == record()
    store.close()


def _cas_rounds(path: str, rounds: int, barrier: Any, out: Any, name: str) -> None:
    """Worker process: each round, compare-and-set the round's expected version."""
    store = SQLiteStore(path)
    wins = []
    for expected in range(1, rounds + 1):
        candidate = record(version=expected + 1, message=name)
        barrier.wait(timeout=60)
        wins.append(store.compare_and_set("p1", expected, candidate))
        barrier.wait(timeout=60)
    store.close()
    out.put((name, wins))


def test_sqlite_concurrent_compare_and_set_from_2_processes(tmp_path: Path) -> None:
    path, rounds = tmp_path / "s.sqlite3", 5
    store = SQLiteStore(path)
    store.create(record())
    ctx = multiprocessing.get_context("spawn")
    barrier, out = ctx.Barrier(2), ctx.Queue()
    workers = [ctx.Process(target=_cas_rounds, args=(str(path), rounds, barrier, out, name))
               for name in ("a", "b")]
    for worker in workers:
        worker.start()
    try:
        results = dict(out.get(timeout=120) for _ in workers)
    finally:
        for worker in workers:
            worker.join(timeout=30)
            if worker.is_alive():
                worker.terminate()
    assert [worker.exitcode for worker in workers] == [0, 0]
    for k in range(rounds):   # exactly one process won each round
        assert results["a"][k] != results["b"][k]
        latest = store.get("p1", k + 2)
        assert latest is not None and results[latest.message][k]
    assert store.latest_version("p1") == rounds + 1
    store.close()


def test_plans_expire_after_ttl(make_store: StoreFactory) -> None:
    store = make_store(ttl_s=1.0)
    store.create(record())
    time.sleep(0.6)
    assert store.compare_and_set("p1", 1, record(version=2))   # refreshes every version
    time.sleep(0.6)
    assert store.get("p1", 1) == record() and store.latest_version("p1") == 2
    time.sleep(1.2)
    assert store.get("p1") is None and store.get("p1", 1) is None
    assert store.latest_version("p1") is None
    assert not store.compare_and_set("p1", 2, record(version=3))
    store.create(record(message="new session"))   # expired ids are free
    assert store.get("p1") == record(message="new session")


def test_open_store_picks_the_backend(tmp_path: Path, redis_db: str) -> None:
    store = open_store(tmp_path / "data", None, ttl_s=3600.0)
    assert isinstance(store, SQLiteStore) and (tmp_path / "data/sessions.sqlite3").exists()
    store.close()
    shared = open_store(tmp_path / "unused", redis_db, ttl_s=60.0)
    assert isinstance(shared, RedisStore) and shared.ping()
    shared.close()
    assert not (tmp_path / "unused").exists()
    with_no_server = open_store(tmp_path, "redis://127.0.0.1:1/13", ttl_s=60.0)
    assert not with_no_server.ping()


def test_a_store_without_auto_checkpoints_leaves_the_log_to_a_checkpointing_one(
        tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite3"
    writer = SQLiteStore(path, auto_checkpoint=False)
    assert writer._db.execute("PRAGMA wal_autocheckpoint").fetchone() == (0,)
    for k in range(30):                     # ~1,900 pages of log: past SQLite's 1,000
        writer.create(record(plan_id=f"p{k}", n=3000))
    # nothing copied into the database file yet (SQLite would have at 4 MB of log)
    assert (tmp_path / "s.sqlite3-wal").stat().st_size > 4_000_000
    assert path.stat().st_size < 100_000
    keeper = SQLiteStore(path, checkpoint_every_s=0.05)
    try:
        deadline = time.monotonic() + 10.0
        while path.stat().st_size < 4_000_000 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert path.stat().st_size > 4_000_000   # the keeper's thread copied the log
        assert writer.get("p29") is not None and keeper.get("p0") is not None
    finally:
        keeper.close()
        writer.close()
    assert keeper._checkpoints is not None and not keeper._checkpoints.is_alive()
