"""The benchmark's scenarios by name: the public built-ins and the generated families.

Public: the seed paper's scenarios as reconstructed in ``planner/scenarios`` (read with
:func:`rksp.planner.core.scenario.builtin_scenario`).  Generated (seed 0 layouts, built
by :mod:`bench.harness.families` and :mod:`bench.harness.harbour`): ``forest``,
``harbour``, ``ridge`` and the cost curve ``clutter-10`` ... ``clutter-10000``.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

from bench.harness.families import clutter, forest, ridge
from bench.harness.harbour import harbour
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario

PUBLIC = ("open-water", "narrow-passage", "maze-like", "unknown-static", "dynamic")
COST_CURVE = (10, 100, 1000, 10_000)
GENERATED = ("forest", "harbour", "ridge", *(f"clutter-{n}" for n in COST_CURVE))
ALL = (*PUBLIC, *GENERATED)
#: the public scenarios of the seed's Table 2, in its column order
TABLE2 = ("maze-like", "narrow-passage", "unknown-static", "dynamic")


class ScenarioNameError(ValueError):
    """A scenario name the harness does not know."""


@lru_cache(maxsize=32)
def _generated(name: str) -> dict[str, Any]:
    if name == "forest":
        return forest()
    if name == "harbour":
        return harbour()
    if name == "ridge":
        return ridge()
    if name.startswith("clutter-") and name.removeprefix("clutter-").isdigit():
        return clutter(int(name.removeprefix("clutter-")))
    raise ScenarioNameError(f"scenario {name!r}: not one of {', '.join(ALL)}"
                            " (nor clutter-N, nor a built-in one)")


def scenario(name: str) -> dict[str, Any]:
    """The scenario ``name`` in the project's JSON format (decoded)."""
    if is_generated(name):
        return _generated(name)
    try:
        return builtin_scenario(name)
    except KeyError:
        raise ScenarioNameError(f"scenario {name!r}: not one of {', '.join(ALL)}"
                                " (nor clutter-N, nor a built-in one)") from None


@lru_cache(maxsize=32)
def problem(name: str) -> PlanningProblem:
    """The planning problem of scenario ``name`` (cruise objective); ``ValueError`` naming
    the field when the scenario is invalid."""
    built = build_problem(scenario(name))
    if not isinstance(built, PlanningProblem):
        raise ValueError(f"scenario {name}: {built.message}")
    return built


def is_generated(name: str) -> bool:
    """Whether ``name`` is built by the harness (not a built-in scenario)."""
    return name in GENERATED or name.startswith("clutter-")
