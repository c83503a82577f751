"""Schemathesis against a real server's own OpenAPI schema: no request is answered 5xx.

One ``rksp serve`` in a subprocess (one worker); its ``/openapi.json`` drives
schemathesis's examples, coverage and fuzzing phases for every operation, at most
:data:`MAX_EXAMPLES` fuzzed cases per operation, each held to :data:`DEADLINE`.  Only
``not_a_server_error`` is checked.  So that no generated scenario plans for long, a
``map_case`` hook (it runs in every phase) caps ``options.time_budget_s`` at 1 s and
forces ``options.wait_s`` to 0 on ``POST /plan`` (``POST /plan`` then answers 202 at
once; the test applies it again to the schema's own examples, which no case hook
sees), and the server itself runs with ``RKSP_MAX_BUDGET_S=1``; its queue limit is
raised so that the queued plans are not refused 503.
"""

from __future__ import annotations

from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path
from typing import Any

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from schemathesis.config import SchemathesisConfig

from rksp.service.launch import ServerProcess as Server

ROOT = Path(__file__).resolve().parents[2]
#: fuzzed cases per operation; the wall time of one case (the request and its check)
MAX_EXAMPLES, DEADLINE = 25, timedelta(seconds=10)
#: s, the cap on a generated plan's budget
MAX_BUDGET_S = 1.0


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    running = Server(tmp_path_factory.mktemp("rksp-fuzz"), {
        "RKSP_WORKERS": "1", "RKSP_QUEUE_LIMIT": "10000",
        "RKSP_MAX_BUDGET_S": str(MAX_BUDGET_S)})
    running.start()
    yield running
    running.stop()


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def map_case(context: Any, case: Any) -> Any:
    """Schema hook: a ``POST /plan`` body's plan is short and not waited for
    (``options.time_budget_s`` <= 1 s, ``options.wait_s`` 0); a malformed ``options``
    (not an object, a string budget) is left as generated, to be refused."""
    operation = case.operation
    if operation.method.upper() != "POST" or operation.path != "/plan":
        return case
    if not isinstance(case.body, dict):
        return case
    body = dict(case.body)
    if "options" not in body:
        body["options"] = {}
    options = body["options"]
    if isinstance(options, dict):
        options = dict(options)
        budget = options.get("time_budget_s", MAX_BUDGET_S + 1.0)
        if _number(budget) and budget > MAX_BUDGET_S:
            options["time_budget_s"] = MAX_BUDGET_S
        wait = options.get("wait_s", 1.0)
        if _number(wait) and wait > 0:
            options["wait_s"] = 0.0
        body["options"] = options
    case.body = body
    return case


def _schema() -> Any:
    """The service's OpenAPI schema, configured here (no schemathesis.toml is read).

    Schemathesis's lazy loader (``schemathesis.pytest.from_fixture``, which would load
    ``/openapi.json`` from the server fixture) fails on pytest 9.2 ("'Function' object
    has no attribute '_nodeid'", schemathesis 4.32.5), so the schema is the app's own,
    built at collection without starting anything, and
    :func:`test_the_fuzzed_schema_is_the_one_the_server_serves` holds it to the running
    server's ``/openapi.json``."""
    from rksp.service.app import create_app
    from rksp.service.settings import Settings

    config = SchemathesisConfig.from_dict({
        "request-timeout": 30,
        "generation": {"max-examples": MAX_EXAMPLES},
        "phases": {"examples": {"enabled": True}, "coverage": {"enabled": True},
                   "fuzzing": {"enabled": True}, "stateful": {"enabled": False}},
    })
    loaded = schemathesis.openapi.from_dict(create_app(Settings()).openapi(), config=config)
    loaded.hook(map_case)
    return loaded


schema = _schema()


def test_the_fuzzed_schema_is_the_one_the_server_serves(server: Server) -> None:
    served = httpx.get(f"{server.url}/openapi.json", timeout=30.0)
    assert served.status_code == 200, served.text
    assert served.json() == schema.raw_schema


@schema.parametrize()
@settings(max_examples=MAX_EXAMPLES, deadline=DEADLINE, database=None,
          suppress_health_check=list(HealthCheck))
def test_no_request_is_a_server_error(case: Any, server: Server) -> None:
    # the schema's own examples (the examples phase) do not pass through case hooks
    map_case(None, case)
    case.call_and_validate(base_url=server.url, checks=[not_a_server_error])


def test_every_operation_is_its_own_test(request: pytest.FixtureRequest) -> None:
    """Each operation's fuzz test has its own node id (``tests/conftest.py``), so the
    parallel runner runs every one of them."""
    fuzzed = [item.nodeid for item in request.session.items
              if item.name.startswith("test_no_request_is_a_server_error[")]
    assert len(fuzzed) == len(set(fuzzed)) == 8, fuzzed
