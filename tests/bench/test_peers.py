"""The OMPL peer driver on open-water: both models, judged by the flyability check."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np

from bench.harness import scenarios as catalogue
from bench.harness.judge import closed_loop_trajectory, judge
from bench.harness.peers import run_peer
from tests.bench.kinematic import assert_kinematic_path_kept


def test_closed_loop_peer_flies_our_vehicle_into_the_goal(peer_driver: Path,
                                                           tmp_path: Path) -> None:
    problem = catalogue.problem("open-water")
    result = run_peer(problem, "RRT", "closed-loop", 10.0, 0, tmp_path)
    assert result.solved and result.vertices > 1 and result.ompl_version.startswith("1.")
    trajectory = closed_loop_trajectory(result, problem)
    assert np.allclose(trajectory.states[0], problem.start_state)
    assert problem.goal.contains(trajectory.states[-1])
    verdict = judge(trajectory, problem)
    assert verdict.verified, verdict.reason
    # seeded: the same seed grows the same tree and returns the same path
    again = run_peer(problem, "RRT", "closed-loop", 10.0, 0, tmp_path)
    assert np.array_equal(again.states, result.states)


def test_kinematic_peer_keeps_its_model_and_is_flown_by_our_vehicle(peer_driver: Path,
                                                                     tmp_path: Path) -> None:
    problem = catalogue.problem("open-water")
    result = run_peer(problem, "KPIECE1", "kinematic", 10.0, 1, tmp_path)
    assert result.solved
    assert_kinematic_path_kept(result, problem)


def test_driver_names_a_bad_line(peer_driver: Path, tmp_path: Path) -> None:
    bad = tmp_path / "bad.peer"
    bad.write_text("rksp-peer-problem 1\nbounds 0 0 0 10 10\n")
    done = subprocess.run([str(peer_driver), "--problem", str(bad), "--planner", "RRT",
                           "--model", "kinematic", "--budget", "1", "--seed", "0"],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 2
    assert "bad.peer:2: expected 6 numbers, got 5" in done.stderr
