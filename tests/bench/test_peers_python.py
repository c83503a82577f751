"""The Python-bindings fallback peer on open-water: the kinematic model, judged as the
C++ driver's paths are; the planners it cannot construct; run_ompl falling back to it."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from bench.harness import peers_python
from bench.harness import scenarios as catalogue
from bench.harness.peers import PeerError, PeerResult
from bench.harness.planners import run_ompl
from tests.bench.kinematic import assert_kinematic_path_kept

BUDGET_S = 5.0


@pytest.fixture(scope="module")
def rrt() -> PeerResult:
    return peers_python.run_python_peer(catalogue.problem("open-water"), "RRT", "kinematic",
                                        BUDGET_S, 0)


def test_python_rrt_keeps_its_model_and_is_flown_by_our_vehicle(rrt: PeerResult) -> None:
    problem = catalogue.problem("open-water")
    assert rrt.solved and rrt.vertices > 1 and rrt.distance_to_goal_m == 0.0
    assert rrt.ompl_version == "2.0.1" and rrt.dt == 0.5
    assert rrt.columns == ("x", "y", "z", "yaw", "pitch") and rrt.states.shape[1] == 5
    sc = problem.scenario
    assert np.allclose(rrt.states[0], [*sc.start_position, sc.start_yaw, sc.start_pitch])
    assert_kinematic_path_kept(rrt, problem)


def test_same_seed_same_path(rrt: PeerResult) -> None:
    # OMPL warns that re-seeding after the first run is not deterministic, but every
    # generator of a run is made after its seed: the same seed grows the same tree
    again = peers_python.run_python_peer(catalogue.problem("open-water"), "RRT",
                                         "kinematic", BUDGET_S, 0)
    assert again.vertices == rrt.vertices
    assert np.array_equal(again.states, rrt.states)


@pytest.mark.parametrize(("planner", "model", "reason"), [
    ("SST", "kinematic", "construct no SST planner"),
    ("PDST", "kinematic", "construct no PDST planner"),
    ("RRT", "closed-loop", "closed-loop model needs the C++ driver")])
def test_what_the_bindings_cannot_plan_is_a_peer_error(planner: str, model: str,
                                                       reason: str) -> None:
    with pytest.raises(PeerError, match=re.escape(reason)):
        peers_python.run_python_peer(catalogue.problem("open-water"), planner, model, 1.0, 0)


def test_run_ompl_falls_back_to_the_bindings_without_the_driver(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("RKSP_OMPL_PEER", str(tmp_path / "no-such-driver"))
    problem = catalogue.problem("open-water")
    base = {"scenario": "open-water", "seed": 1, "budget_s": BUDGET_S, "code_version": "t"}
    [record] = run_ompl(problem, "KPIECE1/kinematic", 1, BUDGET_S, tmp_path, base)
    assert record.implementation == "ompl-python 2.0.1"
    assert record.solved and record.verified, record.reason
    [failed] = run_ompl(problem, "SST/kinematic", 1, BUDGET_S, tmp_path, base)
    assert failed.implementation.startswith("ompl-python") and not failed.solved
    assert failed.reason is not None and "construct no SST" in failed.reason
