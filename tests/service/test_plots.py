"""The figures of plans and missions: documents, PNGs of the promised size that are not
blank, every axis with its unit, the limits drawn, the sonar's detections, bad documents.

One RKP plan of open-water (unrefined: a fraction of a second; its path is then RKP's own,
which the document recovers from the tree) and one short unrefined mission over a small
scenario with a hidden and a moving sphere (about 4 s), made once per module; three PNGs
are written (a few seconds each).
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.image import imread

from rksp.mission.flight import MissionResult, fly_mission
from rksp.mission.interface import InProcessPlanner
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario, parse_scenario
from rksp.planner.pipeline import PlanResult, plan
from rksp.planner.rkp.planner import RKPSettings
from rksp.service.plot_document import PATH_POINTS, TREE_POINTS, thinned
from rksp.service.plot_input import PlotInput, plot_input
from rksp.service.plot_sonar import detections
from rksp.service.plots import (
    MISSION_SIZE_PX,
    PLAN_SIZE_PX,
    PlotError,
    draw,
    mission_document,
    mission_input,
    plan_document,
    plan_input,
    plot_file,
    plot_mission,
)


def _problem(raw: dict[str, Any]) -> PlanningProblem:
    problem = build_problem(raw)
    assert isinstance(problem, PlanningProblem), problem
    return problem


@pytest.fixture(scope="module")
def planned() -> tuple[dict[str, Any], PlanResult]:
    raw = builtin_scenario("open-water")
    result = plan(_problem(raw), RKPSettings(seed=0), Deadline.after(20.0), refine=False)
    assert result.status.value == "EXACT" and result.trajectory is not None
    return raw, result


#: a 260 m square with a box, a hidden sphere on the unrefined seed-0 path and a sphere
#: moving across it (placed from that path), so that the mission senses both and re-plans
#: (the hidden one moved onto the guided path, which runs about the diagonal)
MINI: dict[str, Any] = {
    "name": "plot-test", "bounds": {"min": [0, 0, 0], "max": [260, 260, 40]},
    "start": {"position": [20, 20, 10], "yaw": 0.785398},
    "goal": {"position": [235, 235, 12], "radius": 10},
    "obstacles": [{"id": "b1", "type": "box", "center": [80, 150, 20], "size": [30, 20, 40],
                   "yaw": 0.3}],
    "unknown_obstacles": [{"id": "u1", "type": "sphere", "center": [140.0, 140.0, 11.0],
                           "radius": 8.0}],
    "moving_obstacles": [{"id": "m1", "type": "sphere", "center": [125.0, 38.0, 13.3],
                          "radius": 5.0, "velocity": [-0.5, 0.5, 0.0]}],
    "clearance": 2.0,
}


@pytest.fixture(scope="module")
def flown() -> tuple[dict[str, Any], MissionResult]:
    raw = copy.deepcopy(MINI)
    problem = _problem(raw)
    mission = fly_mission(problem, InProcessPlanner(problem, refine=False), 0)
    assert mission.status.value == "REACHED", mission.stats
    assert any(r.status.value == "REPLANNED" for r in mission.replans)
    return raw, mission


def _png(path: Path) -> np.ndarray:
    assert path.stat().st_size > 50_000
    return imread(path)


def _assert_a_figure(image: np.ndarray, size: tuple[int, int]) -> None:
    """The promised pixel size, and real content: varied pixels, many colours, ink."""
    assert (image.shape[1], image.shape[0]) == size
    rgb = image[..., :3]
    assert rgb.std() > 0.1
    packed = (rgb * 255).astype(np.uint32) @ np.array([1 << 16, 1 << 8, 1], dtype=np.uint32)
    assert len(np.unique(packed)) > 200                   # colours
    assert (rgb.min(axis=2) < 0.9).mean() > 0.05         # not almost all white


def test_plan_document_carries_the_scenario_the_tree_and_rkps_path(
        planned: tuple[dict[str, Any], PlanResult]) -> None:
    raw, result = planned
    document = json.loads(json.dumps(plan_document(raw, result)))   # JSON all through
    assert document["scenario"] == raw
    assert {"status", "refinement", "trajectory", "waypoints", "stats"} <= document.keys()
    tree = document["plot"]["tree"]
    assert len(tree) == len(result.tree_edges)
    assert sum(len(edge) for edge in tree) <= max(TREE_POINTS, 2 * len(tree))
    for edge, full in zip(tree, result.tree_edges, strict=True):
        assert edge[0] == pytest.approx(full[0, :2], abs=0.006)
        assert edge[-1] == pytest.approx(full[-1, :2], abs=0.006)
    # unrefined, the plan is RKP's path: the branch recovered from the tree is it exactly
    assert result.trajectory is not None
    assert np.allclose(document["plot"]["rkp_path"],
                       thinned(result.trajectory.states[:, :3], PATH_POINTS), atol=0.006)


def _same_input(a: PlotInput, b: PlotInput) -> None:
    for name in ("kind", "status", "refinement", "message", "stats"):
        assert getattr(a, name) == getattr(b, name), name
    for name in ("t", "states", "controls", "waypoints", "rkp_path", "initial"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for name in ("tree", "sections"):
        assert all(np.array_equal(x, y) for x, y in zip(getattr(a, name), getattr(b, name),
                                                        strict=True)), name
    assert a.replans == b.replans and a.first_seen == b.first_seen


def test_plan_figure_from_its_document_file(planned: tuple[dict[str, Any], PlanResult],
                                            tmp_path: Path) -> None:
    raw, result = planned
    source = tmp_path / "plan.json"
    source.write_text(json.dumps(plan_document(raw, result)), encoding="utf-8")
    plot_file(source, tmp_path / "plan.png")
    _assert_a_figure(_png(tmp_path / "plan.png"), PLAN_SIZE_PX)
    # plot_plan (the result in hand) draws what the file holds
    from_file = plot_input(json.loads(source.read_text(encoding="utf-8")))
    _same_input(plan_input(parse_scenario(raw), result), from_file)


def test_mission_figure_has_its_size_and_content(
        flown: tuple[dict[str, Any], MissionResult], tmp_path: Path) -> None:
    raw, mission = flown
    plot_mission(tmp_path / "nested" / "run.png", parse_scenario(raw), mission)
    _assert_a_figure(_png(tmp_path / "nested" / "run.png"), MISSION_SIZE_PX)
    from_file = plot_input(json.loads(json.dumps(mission_document(raw, mission))))
    _same_input(mission_input(parse_scenario(raw), mission), from_file)


def test_sonar_detections_replay_the_missions_own(
        flown: tuple[dict[str, Any], MissionResult]) -> None:
    raw, mission = flown
    found = {d.ident: d for d in detections(plot_input(mission_document(raw, mission)))}
    triggered = [r.t for r in mission.replans if r.trigger == "unknown obstacle u1 detected"]
    assert found["u1"].kind == "hidden" and [found["u1"].t] == triggered
    assert found["m1"].kind == "moving" and found["m1"].t == mission.first_seen["m1"]
    # without the recorded sighting, the replay along the straight track finds the same ping
    document = mission_document(raw, mission)
    del document["plot"]["first_seen"]
    assert detections(plot_input(document))[0].t == pytest.approx(mission.first_seen["m1"])


def _lines_at(ax: Any, y: float) -> bool:
    return any(np.allclose(line.get_ydata(), y) for line in ax.get_lines())


def test_every_panel_has_units_a_legend_and_the_vehicles_limits(
        flown: tuple[dict[str, Any], MissionResult]) -> None:
    raw, mission = flown
    fig = draw(plot_input(mission_document(raw, mission)))
    panels = {ax.get_title(): ax for ax in fig.axes if ax.axison}
    assert {"top view", "depth profile over the section along the ground track", "attitude",
            "Euler rates", "fins", "fin rates", "thrust", "thrust rate"} <= panels.keys()
    first = next(r.t for r in mission.replans if r.status.value == "REPLANNED")
    assert any(title.startswith(f"re-plan at t = {first:g} s") for title in panels)  # close view
    for title, ax in panels.items():
        assert "(" in ax.get_xlabel() and "(" in ax.get_ylabel(), title     # units
        if title != "top view" and not title.startswith("re-plan at"):   # the map's legend
            assert ax.get_legend() is not None, title
    limits = {"attitude": 12.0, "Euler rates": 3.0, "fins": 15.0, "fin rates": 20.0,
              "thrust rate": 40.0}
    for title, limit in limits.items():
        assert _lines_at(panels[title], limit) and _lines_at(panels[title], -limit), title
    assert _lines_at(panels["thrust"], 0.0) and _lines_at(panels["thrust"], 20.0)
    legend = next(ax for ax in fig.axes if not ax.axison).get_legend()
    labels = " | ".join(t.get_text() for t in legend.get_texts())
    for words in ("start", "goal", "known obstacle", "hidden obstacle", "moving obstacle",
                  "initial plan", "executed path", "re-planned sections", "sonar cone"):
        assert words in labels


def test_a_plan_without_trajectory_draws_its_scenario(tmp_path: Path) -> None:
    raw = builtin_scenario("open-water")
    source = tmp_path / "failed.json"
    source.write_text(json.dumps({"status": "INVALID_GOAL", "message": "goal.position: inside"
                                  " s1", "trajectory": [], "waypoints": [], "stats": {}}),
                      encoding="utf-8")
    plot_file(source, tmp_path / "failed.png", scenario=raw)
    image = _png(tmp_path / "failed.png")
    assert (image.shape[1], image.shape[0]) == PLAN_SIZE_PX and image[..., :3].std() > 0.05


@pytest.fixture(scope="module")
def document(planned: tuple[dict[str, Any], PlanResult]) -> dict[str, Any]:
    return plan_document(*planned)


def _changed(base: dict[str, Any], **changes: Any) -> dict[str, Any]:
    """``base`` (copied) with ``a__b__0`` = value set (``KeyError``: deleted)."""
    document = copy.deepcopy(base)
    for path, value in changes.items():
        target = document
        keys = path.split("__")
        for key in keys[:-1]:
            target = target[int(key)] if isinstance(target, list) else target[key]
        last = keys[-1]
        if value is KeyError:
            del target[last]
        elif isinstance(target, list):
            target[int(last)] = value
        else:
            target[last] = value
    return document


@pytest.mark.parametrize(("changes", "field", "words"), [
    ({"trajectory": KeyError}, "document", "neither a plan"),
    ({"scenario": KeyError}, "scenario", "carries no scenario"),
    ({"scenario__bounds__max": [0, 400, 50]}, "scenario.bounds.max[0]", "must exceed"),
    ({"scenario__vehicle": {"fin_max": 2.0}}, "scenario.vehicle.fin_max", "below 90 deg"),
    ({"trajectory__1__position": [1.0, 2.0]}, "trajectory[1].position", "3 numbers"),
    ({"trajectory__2__t": 0.0}, "trajectory[2].t", "must exceed the previous"),
    ({"trajectory__0__controls": {"rudder": 0.0}}, "trajectory[0].controls", "thrust (N)"),
    ({"plot__kind": "mission"}, "plot.kind", "must be 'plan'"),
    ({"plot__tree__0": [[1.0, 2.0, 3.0]]}, "plot.tree[0]", "lists of finite numbers"),
    ({"plot__rkp_path": [[0.0, "x", 1.0]]}, "plot.rkp_path", "lists of finite numbers"),
    ({"waypoints": [{"yaw": 0.0}]}, "waypoints", "finite numbers"),
])
def test_bad_plan_documents_are_plot_errors_naming_the_field(
        document: dict[str, Any], changes: dict[str, Any], field: str, words: str) -> None:
    with pytest.raises(PlotError) as raised:
        plot_input(_changed(document, **changes))
    assert raised.value.field == field and words in raised.value.message
    assert isinstance(raised.value, ValueError)


def test_bad_files_and_mission_documents_are_plot_errors(
        flown: tuple[dict[str, Any], MissionResult], tmp_path: Path) -> None:
    cases: list[tuple[str, str, str]] = [("missing.json", "source", "cannot be read")]
    (tmp_path / "broken.json").write_text("{not json", encoding="utf-8")
    cases.append(("broken.json", "source", "not valid JSON"))
    (tmp_path / "list.json").write_text("[1, 2]", encoding="utf-8")
    cases.append(("list.json", "document", "must be a JSON object"))
    raw, mission = flown
    document = mission_document(raw, mission)
    document["replans"] = [{"trigger": "x"}]
    (tmp_path / "replans.json").write_text(json.dumps(document), encoding="utf-8")
    cases.append(("replans.json", "replans[0].t", "must be a number"))
    document = mission_document(raw, mission)
    document["plot"]["first_seen"] = {"m1": "soon"}
    (tmp_path / "seen.json").write_text(json.dumps(document), encoding="utf-8")
    cases.append(("seen.json", "plot.first_seen", "obstacle ids to times"))
    for name, field, words in cases:
        with pytest.raises(PlotError) as raised:
            plot_file(tmp_path / name, tmp_path / "out.png")
        assert raised.value.field == field and words in raised.value.message, name
    assert not (tmp_path / "out.png").exists()
