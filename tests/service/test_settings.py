"""The service's settings: every RKSP_* variable read in one place, defaults, and a bad
value refused naming the variable and the reason; the warm whole-plan solvers."""

from __future__ import annotations

from pathlib import Path

import pytest

from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario
from rksp.planner.lrk.section_refine import SECTION_NODES
from rksp.planner.npo.refine import node_count, ocp_shape
from rksp.planner.npo.solver_cache import ocp_for
from rksp.service.jobs import warm_up
from rksp.service.settings import Settings, SettingsError


def test_absent_variables_keep_the_defaults() -> None:
    assert Settings.from_env({}) == Settings()
    assert Settings().warm_node_counts == (48, 64, 96)


def test_every_variable_is_read() -> None:
    settings = Settings.from_env({
        "RKSP_DATA_DIR": "/srv/rksp", "RKSP_REDIS_URL": "redis://h:6379/2",
        "RKSP_API_KEYS": " a, b ,", "RKSP_WORKERS": "3", "RKSP_QUEUE_LIMIT": "5",
        "RKSP_MAX_BUDGET_S": "60", "RKSP_MAX_BODY_BYTES": "5000", "RKSP_SESSION_TTL_S": "30",
        "RKSP_REPLAN_BUDGET_S": "1.5", "RKSP_WARM_NODE_COUNTS": "32, 64",
        "RKSP_REPLAN_WORKERS": "4", "RKSP_PLANNING_NICE": "0", "RKSP_PLANNING_IDLE": "No"})
    assert settings == Settings(Path("/srv/rksp"), "redis://h:6379/2", frozenset({"a", "b"}),
                                3, 4, 0, False, 5, 60.0, 5000, 30.0, 1.5, (32, 64))
    assert Settings.from_env({"RKSP_PLANNING_IDLE": "1"}).planning_idle
    assert Settings.from_env({}).planning_idle
    assert Settings.from_env({"RKSP_WARM_NODE_COUNTS": "none"}).warm_node_counts == ()


@pytest.mark.parametrize(("variable", "value", "reason"), [
    ("RKSP_WORKERS", "two", "must be an integer"),
    ("RKSP_WORKERS", "0", "must be in [1, 64]"),
    ("RKSP_REPLAN_WORKERS", "0", "must be in [1, 64]"),
    ("RKSP_PLANNING_NICE", "20", "must be in [0, 19]"),
    ("RKSP_PLANNING_IDLE", "maybe", "must be one of 1/true/yes/on/0/false/no/off"),
    ("RKSP_MAX_BUDGET_S", "inf", "positive finite"),
    ("RKSP_REPLAN_BUDGET_S", "-1", "positive finite"),
    ("RKSP_WARM_NODE_COUNTS", "64,x", "comma-separated integers"),
    ("RKSP_WARM_NODE_COUNTS", "63", "[63] not among the node counts"),
])
def test_a_bad_value_names_the_variable_and_the_reason(variable: str, value: str,
                                                       reason: str) -> None:
    with pytest.raises(SettingsError) as raised:
        Settings.from_env({variable: value})
    assert raised.value.variable == variable
    assert reason in str(raised.value) and str(raised.value).startswith(variable)


def test_a_worker_warms_the_whole_plan_solvers_of_its_node_counts() -> None:
    problem = build_problem(builtin_scenario("open-water"))
    assert isinstance(problem, PlanningProblem)
    n = node_count(330.0)                     # an open-water plan's shape
    warm_up((n,))
    hits = ocp_for.cache_info().hits
    ocp_for(ocp_shape(problem, n))            # what refining such a plan asks for
    assert ocp_for.cache_info().hits == hits + 1


def test_a_planning_worker_warms_the_solvers_of_the_replans_sections() -> None:
    problem = build_problem(builtin_scenario("open-water"))
    assert isinstance(problem, PlanningProblem)
    ocp_for.cache_clear()                     # what other tests built does not count
    warm_up((node_count(330.0),))
    hits = ocp_for.cache_info().hits
    for n in SECTION_NODES:                   # what refining a re-plan's section asks for
        ocp_for(ocp_shape(problem, n))
    assert ocp_for.cache_info().hits == hits + len(SECTION_NODES)
