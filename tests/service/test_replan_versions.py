"""Versions of a re-plan against the store: the server's own refinement gives way."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path

import pytest

from rksp.planner.core.scenario import builtin_scenario
from rksp.service import jobs
from rksp.service.jobs import JobError
from rksp.service.replan_jobs import _latest, _store_repaired, replanner_for
from rksp.service.store import PlanRecord
from rksp.service.store_sqlite import SQLiteStore
from rksp_client.types import ReplanRequest
from tests.service.test_store import record


@pytest.fixture
def store(tmp_path: Path) -> Iterator[SQLiteStore]:
    opened = SQLiteStore(tmp_path / "s.sqlite3")
    before = jobs._WORKER.store
    jobs._WORKER.store = opened
    yield opened
    jobs._WORKER.store = before
    opened.close()


def _refinement_of(version: int) -> PlanRecord:
    rec = record(version=version + 1)
    return dataclasses.replace(rec, stats={"replan": {"refines_version": version}})


def _call(version: int) -> ReplanRequest:
    return ReplanRequest.model_validate({"plan_id": "p1", "version": version, "t": 10.0})


def test_the_named_version_when_it_is_the_latest(store: SQLiteStore) -> None:
    store.create(record())
    named, latest = _latest("key-1", _call(1))
    assert named.version == 1 and latest == 1


def test_a_refinement_of_the_named_version_does_not_make_it_stale(store: SQLiteStore) -> None:
    store.create(record())
    assert store.compare_and_set("p1", 1, _refinement_of(1))
    named, latest = _latest("key-1", _call(1))
    assert named.version == 1 and latest == 2      # re-planned from what the vehicle flies
    stored = _store_repaired(_call(1), latest, record(version=3))
    assert stored.version == 3 and store.latest_version("p1") == 3


def test_a_re_plan_is_still_stale_after_another_re_plan(store: SQLiteStore) -> None:
    store.create(record())
    assert store.compare_and_set("p1", 1, record(version=2))   # somebody's re-plan
    with pytest.raises(JobError) as err:
        _latest("key-1", _call(1))
    assert err.value.code == "VERSION_CONFLICT" and err.value.field == "version"


def test_a_refinement_that_lands_during_the_call_gives_way(store: SQLiteStore) -> None:
    store.create(record())
    _, latest = _latest("key-1", _call(1))
    assert store.compare_and_set("p1", 1, _refinement_of(1))     # lands meanwhile
    stored = _store_repaired(_call(1), latest, record(version=2))
    assert stored.version == 3 and store.get("p1").version == 3
    assert store.get("p1", 2).stats["replan"]["refines_version"] == 1   # kept, superseded


def test_of_two_re_plans_of_one_version_the_second_loses(store: SQLiteStore) -> None:
    store.create(record())
    assert _store_repaired(_call(1), 1, record(version=2)).version == 2
    with pytest.raises(JobError) as err:
        _store_repaired(_call(1), 1, record(version=2))
    assert err.value.code == "VERSION_CONFLICT"


def test_plans_of_one_map_share_a_warm_re_planner_whatever_their_seeds() -> None:
    base = dataclasses.replace(record(), scenario=builtin_scenario("open-water"),
                               options={"seed": 1, "time_budget_s": 30.0, "refine": True})
    other = dataclasses.replace(base, options={"seed": 7, "time_budget_s": 5.0,
                                               "refine": False, "wait_s": 0.0})
    slower = dataclasses.replace(base, options={**base.options, "speed": 1.0})
    shared = replanner_for(base, 2.0, refine=False)
    assert replanner_for(other, 2.0, refine=False) is shared
    assert replanner_for(slower, 2.0, refine=False) is not shared     # another problem
    assert replanner_for(base, 2.0, refine=True) is not shared        # refines its sections
