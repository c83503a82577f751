"""The re-planning pool hands large answers over through files that do not outlive them."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from rksp.planner.core.scenario import builtin_scenario
from rksp.service import jobs
from rksp.service.jobs import JobError
from rksp.service.pools import ReplanPool, stop_pool, worker_pool
from rksp.service.replan_jobs import HANDOFF_BYTES, ReplanReply, _handed_off
from rksp.service.settings import Settings
from rksp.service.store import open_store


def test_a_large_body_goes_through_a_file_that_is_read_once(tmp_path: Path,
                                                             monkeypatch: pytest.MonkeyPatch
                                                             ) -> None:
    monkeypatch.setattr(jobs._WORKER, "handoff", tmp_path)
    small = ReplanReply("STILL_VALID", False, b"{}")
    assert _handed_off(small) is small
    body = b"[" + b"1," * HANDOFF_BYTES + b"1]"
    sent = _handed_off(ReplanReply("REPLANNED", True, body, 3))
    assert sent.body == b"" and sent.body_file is not None
    assert Path(sent.body_file).read_bytes() == body
    got = sent.received()
    assert got.body == body and got.body_file is None and got.version == 3
    assert list(tmp_path.iterdir()) == []           # read and gone
    assert got.received() is got


def test_without_a_hand_off_directory_the_body_stays_in_the_reply(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(jobs._WORKER, "handoff", None)
    reply = ReplanReply("REPLANNED", True, b"x" * (2 * HANDOFF_BYTES))
    assert _handed_off(reply) is reply


@pytest.fixture
def planned(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[Settings, np.ndarray]:
    """A data directory holding plan ``p`` (open-water, seed 1, unrefined) and the position
    of its sample 90 s after t = 60 s."""
    store = open_store(tmp_path, None, 3600.0)
    monkeypatch.setattr(jobs._WORKER, "store", store)
    scenario = builtin_scenario("open-water")
    assert jobs.run_plan("p", "o", scenario, {"seed": 1, "refine": False}, 30.0) == "EXACT"
    record = store.get("p")
    assert record is not None
    store.close()
    ahead = record.states[int(np.searchsorted(record.t, 150.0)), :3]
    return Settings.from_env({"RKSP_DATA_DIR": str(tmp_path), "RKSP_REPLAN_WORKERS": "1"}), ahead


def test_a_re_plan_through_the_pool_arrives_whole_and_leaves_no_file(
        planned: tuple[Settings, np.ndarray]) -> None:
    settings, ahead = planned
    pool = ReplanPool(settings)
    try:
        assert all(f.result(timeout=120) is not None for f in pool.warm())
        sphere = {"id": "s", "type": "sphere", "center": ahead.tolist(), "radius": 10.0}
        request = {"plan_id": "p", "version": 1, "t": 60.0, "add": [sphere]}
        reply = pool.replan("o", request, 2.0).result(timeout=60)
        answer = json.loads(reply.body)
        assert reply.status == answer["status"] == "REPLANNED" and reply.body_file is None
        assert len(reply.body) > HANDOFF_BYTES and answer["version"] == 2
        assert answer["section"][0]["t"] <= 60.0 < answer["section"][-1]["t"]
        assert list(pool.handoff.iterdir()) == []
        with pytest.raises(JobError) as err:          # a job's error comes through as it was
            pool.replan("o", {**request, "plan_id": "nope"}, 2.0).result(timeout=60)
        assert err.value.code == "NOT_FOUND" and err.value.field == "plan_id"
    finally:
        pool.close()
    assert not pool.handoff.exists()


@pytest.mark.skipif(not hasattr(os, "SCHED_IDLE"), reason="SCHED_IDLE is Linux's policy")
def test_planning_workers_run_idle_and_nicer_and_re_planners_do_not(tmp_path: Path) -> None:
    settings = Settings.from_env({"RKSP_DATA_DIR": str(tmp_path)})
    planning = worker_pool(settings, 1, nice=3, idle=True)
    plain = worker_pool(settings, 1)
    try:
        assert planning.submit(os.sched_getscheduler, 0).result(60) == os.SCHED_IDLE
        assert planning.submit(os.nice, 0).result(60) == os.nice(0) + 3
        assert plain.submit(os.sched_getscheduler, 0).result(60) == os.sched_getscheduler(0)
    finally:
        stop_pool(planning)
        stop_pool(plain)


def test_a_refused_idle_policy_is_said_and_the_niceness_stays(
        monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture) -> None:
    def refuse(pid: int, policy: int, param: object) -> None:
        raise PermissionError("operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    with caplog.at_level("WARNING", logger="rksp.service.jobs"):
        assert jobs.idle_policy() is False
    assert "SCHED_IDLE refused" in caplog.text
