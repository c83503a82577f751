"""API keys: without one a request is 401; a plan is visible only to the key that made it."""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest

from rksp.planner.core.scenario import builtin_scenario
from tests.service.live import Server


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    running = Server(tmp_path_factory.mktemp("rksp-keys"), {"RKSP_API_KEYS": "alpha, beta"})
    running.start()
    yield running
    running.stop()


def test_keys_are_required_and_plans_are_private_to_their_key(server: Server) -> None:
    body = {**builtin_scenario("open-water"), "options": {"wait_s": 0.0, "refine": False}}
    refused = httpx.post(f"{server.url}/plan", json=body, timeout=30.0)
    assert refused.status_code == 401
    assert refused.json()["error"]["code"] == "UNAUTHORIZED"
    wrong = httpx.post(f"{server.url}/plan", json=body, timeout=30.0,
                       headers={"Authorization": "Bearer gamma"})
    assert wrong.status_code == 401
    made = httpx.post(f"{server.url}/plan", json=body, timeout=30.0,
                      headers={"Authorization": "Bearer alpha"})
    assert made.status_code == 202, made.text
    location = made.headers["Location"]
    mine = httpx.get(f"{server.url}{location}", headers={"X-API-Key": "alpha"}, timeout=30.0)
    assert mine.status_code in (200, 202)
    theirs = httpx.get(f"{server.url}{location}", headers={"X-API-Key": "beta"}, timeout=30.0)
    assert theirs.status_code == 404
    assert theirs.json()["error"]["code"] == "NOT_FOUND"
    # health needs no key
    assert httpx.get(f"{server.url}/livez").status_code == 200
